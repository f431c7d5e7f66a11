"""The Foxglove layout and the RViz config: generated once, and naming only topics the loop
publishes, in the frame it publishes them in."""

import json
from pathlib import Path
import re

import yaml

from auv_domp.view.foxglove_layout import layout_json
from auv_domp.topics import LOOP_TOPICS

CONFIG = Path(__file__).resolve().parents[1] / 'config'
TOPICS = {'/' + name.lstrip('/') for name in LOOP_TOPICS}


def test_the_committed_layout_is_the_generated_one():
    assert (CONFIG / 'foxglove_layout.json').read_text() == layout_json()


def test_the_layout_names_loop_topics_and_draws_in_odom():
    text = (CONFIG / 'foxglove_layout.json').read_text()
    layout = json.loads(text)
    paths = set(re.findall(r'"(/[a-z_/]+)[.\[]', text)) | set(
        re.findall(r'"(/[a-z_/]+)"', text))
    assert paths and paths <= TOPICS, paths - TOPICS
    three_d = layout['content']['items'][0]['content']
    assert three_d['panelType'] == 'ThreeDee'
    assert three_d['config']['followTf'] == three_d['config']['fixedFrame'] == 'odom'


def test_the_tracking_plot_indices_match_the_published_layout():
    from auv_domp.ros.conversions import TRACKING_LABEL
    names = [label.split(' [')[0] for label in TRACKING_LABEL.split(', ')]
    text = (CONFIG / 'foxglove_layout.json').read_text()
    for index, name in ((0, 'e'), (1, 'psi'), (4, 'N'), (5, 'N_max')):
        assert names[index] == name
        assert f'/mpc/tracking.data[{index}]' in text


def test_the_rviz_config_shows_loop_topics_in_odom():
    config = yaml.safe_load((CONFIG / 'auv_domp.rviz').read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'odom'
    topics = {d['Topic']['Value'] for d in manager['Displays'] if 'Topic' in d}
    assert topics == {'/mpc/markers', '/mpc/predicted_path', '/odom'} and topics <= TOPICS


def test_the_committed_rviz_config_is_the_generated_one_and_a_namespace_moves_its_topics():
    from auv_domp.view.rviz_config import rviz_config
    assert (CONFIG / 'auv_domp.rviz').read_text() == rviz_config()
    config = yaml.safe_load(rviz_config('/auv1'))
    topics = {d['Topic']['Value'] for d in config['Visualization Manager']['Displays']
              if 'Topic' in d}
    assert topics == {'/auv1/mpc/markers', '/auv1/mpc/predicted_path', '/auv1/odom'}


def test_a_namespaced_layout_names_its_topics_under_the_namespace():
    text = layout_json('/fleet/auv1')
    paths = set(re.findall(r'"(/[a-z0-9_/]+?)(?:\.|\[|")', text))
    assert '/diagnostics' in paths
    assert {p for p in paths if p != '/diagnostics'} == {
        '/fleet/auv1/' + name.lstrip('/') for name in
        ('mpc/markers', 'mpc/predicted_path', 'mpc/tracking', 'disturbance/current',
         'disturbance/wrench', 'truth/disturbance/current', 'truth/disturbance/wrench')}
