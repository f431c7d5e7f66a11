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
