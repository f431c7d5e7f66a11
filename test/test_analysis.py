"""`auv-domp analyze` and `compare` on the sample bags, and bad input."""

import json
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest

from auv_domp.analysis import analyze
from auv_domp.recording.reader import BagReader
from auv_domp.recording.writer import BagWriter

SAMPLES = Path(__file__).resolve().parents[1] / 'bags' / 'samples'
RUN_KEYS = ('final', 'e_ss', 'max_abs_e', 'iae', 'settling_time', 'max_abs_N', 'N_max',
            'solve_ms', 'solver_failures', 'duration')


def auv_domp(*args):
    exe = Path(sys.executable).with_name('auv-domp')
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize('name', ['paper_A_observer', 'paper_A_no_observer'])
def test_analyze_reproduces_the_metrics_printed_at_recording_time(name):
    printed = json.loads((SAMPLES / name / 'run_metrics.json').read_text())
    analyzed = analyze(SAMPLES / name)
    for key in RUN_KEYS:
        assert analyzed[key] == printed[key], key
    assert not analyzed['truncated']


def test_sample_bags_show_the_observer_effect():
    with_observer = analyze(SAMPLES / 'paper_A_observer')
    without = analyze(SAMPLES / 'paper_A_no_observer')
    # Run A ends before the DO-MPC has settled (see the README's results): a factor, not zero.
    assert abs(without['e_ss']) > 5 * abs(with_observer['e_ss'])
    assert with_observer['estimate_error']['w3']['rms_second_half'] < 0.01


def test_analyze_cli_and_plots(tmp_path):
    plot = tmp_path / 'a.png'
    proc = auv_domp('analyze', str(SAMPLES / 'paper_A_observer'), '--plot', str(plot))
    assert proc.returncode == 0, proc.stderr
    assert 'estimate error' in proc.stdout and plot.is_file()
    assert (tmp_path / 'a_estimates.png').is_file()
    proc = auv_domp('compare', str(SAMPLES / 'paper_A_observer'),
                    str(SAMPLES / 'paper_A_no_observer'), '--plot', str(tmp_path / 'c.png'))
    assert proc.returncode == 0 and (tmp_path / 'c.png').is_file()
    # One row per figure with its unit, fixed decimals, 'not settled' (not 'never s').
    lines = proc.stdout.splitlines()
    iae = next(line for line in lines if line.strip().startswith('IAE'))
    assert iae.split()[1:] == ['10798.4', '11669.2', 'm', 's']
    settle = next(line for line in lines if 'settling time' in line)
    assert settle.count('not settled') == 2 and not settle.rstrip().endswith('s')
    assert 'e+' not in proc.stdout
    # Without --plot compare reads each bag streamed: the figures of the analysis in memory.
    proc = auv_domp('compare', str(SAMPLES / 'paper_A_observer'),
                    str(SAMPLES / 'paper_A_no_observer'), '--json')
    runs = json.loads(proc.stdout)['runs']
    names = ('paper_A_observer', 'paper_A_no_observer')
    assert [json.dumps(r) for r in runs.values()] == [json.dumps(analyze(SAMPLES / name))
                                                      for name in names]


def test_bad_input_is_one_line_and_nonzero(tmp_path):
    (tmp_path / 'notes.mcap').write_text('not a bag')
    for path, message in ((tmp_path / 'absent', 'no such bag'),
                          (tmp_path / 'notes.mcap', 'not an MCAP file')):
        proc = auv_domp('analyze', str(path))
        assert proc.returncode == 2 and message in proc.stderr
        assert 'Traceback' not in proc.stderr and proc.stderr.count('\n') == 1


def test_truncated_bag_is_analysed_and_said_so(tmp_path):
    source = next((SAMPLES / 'paper_A_observer').glob('*.mcap'))
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = source.read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) * 2 // 3])
    shutil.copy(SAMPLES / 'paper_A_observer' / 'metadata.yaml', cut / 'metadata.yaml')
    proc = auv_domp('analyze', str(cut))
    assert proc.returncode == 0, proc.stderr
    assert 'TRUNCATED' in proc.stdout


def test_bag_without_the_loop_topics(tmp_path):
    from test_recording import write_bag
    from auv_domp.recording.writer import BagWriter
    with BagWriter(tmp_path / 'other') as writer:
        writer.add_topic('/chatter_odom', 'nav_msgs/msg/Odometry', [])
    write_bag(tmp_path / 'odom_only', 3)
    for bag in ('other', 'odom_only'):
        proc = auv_domp('analyze', str(tmp_path / bag))
        assert proc.returncode == 2 and 'no messages on' in proc.stderr


def torque(i: int, value: float) -> bytes:
    from test_recording import STORE
    T = STORE.types
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=i // 10, nanosec=(i % 10) * 100_000_000), frame_id='base_link')
    zero = T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
    msg = T['geometry_msgs/msg/WrenchStamped'](header=header, wrench=T['geometry_msgs/msg/Wrench'](
        force=zero, torque=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=value)))
    return bytes(STORE.serialize_cdr(msg, 'geometry_msgs/msg/WrenchStamped'))


def fin(i: int, value: float) -> bytes:
    from test_recording import STORE
    T = STORE.types
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=i // 10, nanosec=(i % 10) * 100_000_000), frame_id='base_link')
    msg = T['sensor_msgs/msg/JointState'](header=header, name=['rudder'],
                                          position=np.array([value]), velocity=np.zeros(0),
                                          effort=np.zeros(0))
    return bytes(STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def loop_bag(path, torques, custom_data=None, fins=None, **writer_options):
    """A bag of odometry at 10 Hz with the torque command ``torques[i]`` (N m) after each
    sample (and the fin angle ``fins[i]``, rad, when given), and ``custom_data`` stored."""
    from test_recording import odometry
    from auv_domp.recording.metadata import qos_profile
    from auv_domp.recording.writer import BagWriter
    with BagWriter(path, custom_data=custom_data, **writer_options) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        writer.add_topic('/rudder_torque', 'geometry_msgs/msg/WrenchStamped',
                         [qos_profile(depth=0)])
        writer.add_topic('/rudder_angle', 'sensor_msgs/msg/JointState', [qos_profile(depth=0)])
        for i, value in enumerate(torques):
            writer.write('/odom', odometry(i), i * 100_000_000, i * 100_000_000)
            writer.write('/rudder_torque', torque(i, value), i * 100_000_000 + 1,
                         i * 100_000_000 + 1)
            if fins is not None:
                writer.write('/rudder_angle', fin(i, fins[i]), i * 100_000_000 + 2,
                             i * 100_000_000 + 2)
    return path


def test_non_finite_and_excessive_commands_are_reported_not_hidden(tmp_path):
    values = [1.0] * 40
    values[10], values[20] = float('nan'), 99.0
    loop_bag(tmp_path / 'hostile', values)
    metrics = analyze(tmp_path / 'hostile')
    assert metrics['non_finite_N'] >= 1 and metrics['beyond_limit_N'] >= 1
    assert metrics['max_abs_N'] == 99.0 and metrics['params_source'] == 'defaults'
    proc = auv_domp('analyze', str(tmp_path / 'hostile'))
    assert proc.returncode == 0, proc.stderr
    assert 'were non-finite' in proc.stdout and 'embedded defaults' in proc.stdout
    assert 'nan' not in proc.stdout.split('max |N|')[1].splitlines()[0]


def test_of_commands_with_one_stamp_the_first_is_held():
    from auv_domp.trace import held_values

    # The answer to the sample at 40 s, then the zero command of an MPC whose odometry went
    # stale with the paused plant's clock still at 40 s.
    commands = [(0.0, 1.0), (0.0, 1.0), (40.0, -10.0), (40.0, 0.0)]
    assert held_values([0.0, 1.0, 40.0], commands).tolist() == [1.0, 1.0, -10.0]


def test_a_bag_whose_stored_parameters_are_an_alias_bomb_is_refused(tmp_path):
    from test_params import BOMB

    stored = BOMB + '/**:\n  ros__parameters:\n    mpc: {Np: *g}\n'
    loop_bag(tmp_path / 'bomb', [1.0] * 40, {'auv_domp.params': stored})
    for command in ('analyze', 'identify'):
        proc = auv_domp(command, str(tmp_path / 'bomb'))
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count('\n') == 1 and 'aliases are not accepted' in proc.stderr


def test_a_recording_cut_short_keeps_its_parameters(tmp_path):
    # The rosbag2 record with custom_data is written at close: a killed recorder's file has
    # only the copy written at its start, which analyze and recover must find.
    from auv_domp.analysis import read_run, read_run_config
    from auv_domp.config import Config, dump_config
    from auv_domp.recording.recover import recover

    config = Config().replace(line__end=[500.0, 0.0], mpc__R=0.5)
    stored = dump_config(config, tmp_path / 'run.yaml').read_text()
    loop_bag(tmp_path / 'run', [1.0] * 300, {'auv_domp.params': stored}, chunk_size=4096)
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = next((tmp_path / 'run').glob('*.mcap')).read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])  # no summary, no metadata.yaml
    metrics = analyze(cut)
    assert metrics['truncated'] and metrics['params_source'] == 'bag'
    assert read_run(cut).config == config
    assert read_run_config(cut) == config  # identify's choice of the plane reads it too
    recover(cut)
    proc = auv_domp('analyze', str(cut), '--json')
    assert proc.returncode == 0, proc.stderr
    again = json.loads(proc.stdout)
    assert not again['truncated'] and again['params_source'] == 'bag'
    assert read_run(cut).config == config


def test_a_fin_commanded_bag_plots_the_angle_it_sent(tmp_path, monkeypatch):
    from auv_domp import plots
    from auv_domp.cli.app import main
    from auv_domp.config import Config, dump_config

    figures = []
    monkeypatch.setattr(plots, '_save', lambda fig, path, title: figures.append(fig) or path)
    angles = [0.1 * (-1) ** (i // 10) for i in range(40)]
    stored = dump_config(Config().replace(plant__input='fin'), tmp_path / 'p.yaml').read_text()
    loop_bag(tmp_path / 'fin', [1.0] * 40, {'auv_domp.params': stored}, fins=angles)
    assert main(['analyze', str(tmp_path / 'fin'), '--plot', str(tmp_path / 'f.png')]) == 0
    fin_axis = figures[0].axes[-1]
    assert fin_axis.get_ylabel() == 'fin angle sent [rad]'
    assert fin_axis.get_lines()[0].get_ydata().tolist() == angles
    # A torque-commanded run (the paper's) keeps the torque panels only.
    figures.clear()
    loop_bag(tmp_path / 'torque', [1.0] * 40, fins=angles)
    assert main(['analyze', str(tmp_path / 'torque'), '--plot', str(tmp_path / 't.png')]) == 0
    assert 'fin angle sent [rad]' not in [ax.get_ylabel() for ax in figures[0].axes]


def test_reading_a_bag_keeps_numbers_not_messages():
    # A recording of hours must fit: the reading keeps numbers, not messages (measured 670
    # bytes per odometry sample on this 250 s bag with the chunk buffers, 417 on 24 h with
    # benchmarks/large_bag.py, 4530 when every decoded estimate message was kept), and
    # reports its progress through the file.
    import tracemalloc
    from auv_domp.analysis import read_run

    bag = SAMPLES / 'paper_A_observer'
    reports = []
    tracemalloc.start()
    try:
        run = read_run(bag, progress=lambda done, total: reports.append((done, total)))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak / run.t.size < 1000
    size = next(bag.glob('*.mcap')).stat().st_size
    assert reports[-1] == (size, size) and len(reports) >= 2
    assert [done for done, _ in reports] == sorted(done for done, _ in reports)


@pytest.fixture
def small_windows(monkeypatch):
    """The streamed analysis with windows, stores and blocks of a few thousand rows, so that
    a sample bag takes many of each (a real recording: 65536 and 262144)."""
    from auv_domp import metrics, streamed_analysis
    monkeypatch.setattr(streamed_analysis, 'WINDOW', 1000)
    monkeypatch.setattr(streamed_analysis, 'SPILL', 777)
    monkeypatch.setattr(metrics, 'BLOCK', 2500)
    monkeypatch.setattr(streamed_analysis, 'BLOCK', 2500)
    fallbacks = []
    original = streamed_analysis.bag_run
    monkeypatch.setattr(streamed_analysis, 'bag_run',
                        lambda numbers: fallbacks.append(1) or original(numbers))
    return fallbacks


@pytest.mark.parametrize('name', ['paper_A_observer', 'paper_A_no_observer'])
def test_the_streamed_analysis_gives_the_figures_of_the_whole_run(name, small_windows):
    # analyze without --plot reads window by window (the estimates arrive out of stamp
    # order: published ahead, confirmed after the next): the JSON of the analysis in
    # memory, to the bit and key by key, with blocks of the same size.
    from auv_domp.streamed_analysis import analyze_streamed
    streamed = analyze_streamed(SAMPLES / name)
    assert not small_windows  # windowed, not read whole
    assert json.dumps(streamed) == json.dumps(analyze(SAMPLES / name))


def test_the_streamed_analysis_takes_the_same_memory_for_a_longer_recording(
        tmp_path, benchmark_script):
    # The sample repeated 1 and 3 times (6025 and 18075 odometry samples): the streamed
    # analysis peaks at the same traced memory (4.0 MB both, measured: the reader's chunks;
    # in memory 4.0 and 7.4 MB). The figures are the same as in memory.
    import tracemalloc
    from auv_domp import metrics, streamed_analysis
    large_bag = benchmark_script('large_bag')  # its writer repeats the sample, later
    peaks = {}
    with pytest.MonkeyPatch.context() as patch:
        for name, value in (('WINDOW', 2048), ('SPILL', 2048), ('BLOCK', 4096)):
            patch.setattr(streamed_analysis, name, value)
        patch.setattr(metrics, 'BLOCK', 4096)
        for copies in (1, 3):
            bag = tmp_path / f'copies{copies}'
            large_bag.write(bag, copies * large_bag.PERIOD_S / 3600)
            tracemalloc.start()
            try:
                figures = streamed_analysis.analyze_streamed(bag)
                peaks[copies] = tracemalloc.get_traced_memory()[1]
            finally:
                tracemalloc.stop()
        assert json.dumps(figures) == json.dumps(analyze(bag))
    assert peaks[3] < 1.1 * peaks[1]


def test_stamp_windows_take_every_row_once_in_bounded_windows(monkeypatch):
    # A paused plant repeats a stamp: a window never ends inside the repeats (the rows of a
    # stamp stay together) and never swallows the rest of the store because the rows read so
    # far end in them. A command repeated after its window is dropped; any other row of a
    # window already taken means the store cannot be windowed.
    from auv_domp import streamed_analysis
    from auv_domp.trace import Rows
    monkeypatch.setattr(streamed_analysis, 'SPILL', 4)  # read back 4 rows at a time
    stamps = [1, 2, 3, 4, 5, 6] + [7] * 6 + [8, 9, 10, 11, 12, 13, 14, 15, 16]
    rows = Rows(2, spill=4)
    for k, stamp in enumerate(stamps):
        rows.append((stamp, k))
    windows = streamed_analysis.StampWindows(rows, 'last')
    taken, ends = [], []
    while True:
        until = windows.boundary(7)
        ends.append(until)
        taken.append(windows.take(until)[:, 1].tolist())
        if until == float('inf'):
            break
    assert ends == [7.0, 14.0, float('inf')]
    assert taken == [list(range(12)), list(range(12, 19)), [19, 20]]

    sent = ((1, 0.1), (2, 0.2), (2, 0.25), (20, 2.0), (2, 0.3), (30, 3.0))
    for late in ((), ((1.5, 9.0),)):
        commands = Rows(2, spill=4)
        for row in sent + late:
            commands.append(row)
        windows = streamed_analysis.StampWindows(commands, 'first')
        assert windows.take(2)[:, 1].tolist() == [0.1, 0.2, 0.25]
        if late:  # 1.5 s came after the 2 s window was taken
            with pytest.raises(streamed_analysis.Unordered):
                windows.take(float('inf'))
        else:  # the 2 s command repeated later: the first of its stamp was taken
            assert windows.take(float('inf'))[:, 1].tolist() == [2.0, 3.0]


def test_a_bag_whose_odometry_goes_back_is_analysed_whole(tmp_path, small_windows,
                                                          benchmark_script):
    # The sample's messages written twice with the same stamps (a plant restarted inside
    # one recording): no window can take them in stamp order, so the stores are read whole
    # and the figures are those of the analysis in memory.
    from auv_domp.recording.reader import BagReader
    from auv_domp.recording.writer import BagWriter
    from auv_domp.streamed_analysis import analyze_streamed
    large_bag = benchmark_script('large_bag')  # its writer repeats the sample, later
    reader = BagReader(large_bag.SAMPLE)
    messages = [m for m in reader.messages(large_bag.TOPICS)]
    with BagWriter(tmp_path / 'twice', custom_data={}) as writer:
        for topic in sorted(large_bag.TOPICS):
            writer.add_topic(topic, reader.types[topic], [])
        for copy in range(2):
            for m in messages:
                stamp = m.log_time + copy * 300 * 10 ** 9
                writer.write(m.topic, m.data, stamp, stamp)
    streamed = analyze_streamed(tmp_path / 'twice')
    assert small_windows == [1]
    assert json.dumps(streamed) == json.dumps(analyze(tmp_path / 'twice'))


def _drawn(t, values, run_t, run_values, points):
    """A curve of a Series against the run's: the run itself up to ``points`` samples, else
    at most that many of its samples, in order, with its first and last and every channel's
    largest and smallest."""
    if not len(run_t):
        assert not len(t)
        return
    values = np.reshape(values, (len(t), -1))
    run_values = np.reshape(run_values, (len(run_t), -1))
    if len(run_t) <= points:
        np.testing.assert_array_equal(t, run_t)
        np.testing.assert_array_equal(values, run_values)
        return
    index = np.searchsorted(run_t, t)
    assert len(t) <= points and np.all(np.diff(index) > 0)
    assert index[0] == 0 and index[-1] == len(run_t) - 1
    np.testing.assert_array_equal(t, run_t[index])
    np.testing.assert_array_equal(values, run_values[index])
    for c in range(run_values.shape[1]):
        assert values[:, c].max() == run_values[:, c].max()
        assert values[:, c].min() == run_values[:, c].min()


def test_the_figures_draw_the_run_or_its_extremes_beyond_their_points(tmp_path, small_windows,
                                                                      monkeypatch):
    # analyze --plot and compare --plot draw the Series of the streamed analysis: the arrays
    # of the run read whole (read_run) to the bit, and beyond PLOT_POINTS per stretch of it
    # the first, last, largest and smallest of each channel, so that no excursion is lost
    # (a torque spike of one sample in a day); the fin angle sent too, and for a bag that
    # cannot be windowed the same of the run read whole. So a recording of any length is
    # drawn in bounded memory.
    from auv_domp import streamed_analysis
    from auv_domp.analysis import read_run
    angles = [0.1 * (-1) ** (i // 10) for i in range(3000)]
    torques = [1.0] * 3000
    torques[1234] = 9.0  # one sample
    fin_bag = loop_bag(tmp_path / 'fin', torques, fins=angles)
    reader = BagReader(SAMPLES / 'paper_A_observer')
    messages = list(reader.messages())
    with BagWriter(tmp_path / 'twice', custom_data={}) as writer:
        for topic in sorted(reader.types):
            writer.add_topic(topic, reader.types[topic], [])
        for copy in range(2):  # the same stamps twice: read whole
            for m in messages:
                writer.write(m.topic, m.data, m.log_time + copy, m.log_time + copy)
    for bag, whole in ((SAMPLES / 'paper_A_observer', False), (fin_bag, False),
                       (tmp_path / 'twice', True)):
        run = read_run(bag)
        for points in (20_000, 700):
            small_windows.clear()
            monkeypatch.setattr(streamed_analysis, 'PLOT_POINTS', points)
            metrics, series = streamed_analysis.analyze_with_series(bag)
            assert bool(small_windows) == whole
            assert (run.t.size <= points) == (points == 20_000)
            fin = () if run.fin is None else (run.fin,)
            assert (series.fin is None) == (run.fin is None)
            _drawn(series.t, np.column_stack((series.x, series.N, *(
                () if series.fin is None else (series.fin,)))),
                run.t, np.column_stack((run.x, run.N, *fin)), points)
            for got, want in ((series.w_hat, run.w_hat), (series.w_true, run.w_true)):
                _drawn(*got, *want, points)
        assert json.dumps(metrics) == json.dumps(analyze(bag))


def test_identify_reads_only_the_part_of_the_recording_asked_for(tmp_path):
    # identify --start/--duration: the odometry samples within the part (from the first
    # odometry stamp) and the commands over it, the one in force at its start first; the
    # rest of a long mission's bag is streamed past, not kept, and the reading stops a
    # minute after the part (SPAN_SETTLE), with the bag's stored parameters.
    from auv_domp.analysis import read_recording
    bag = SAMPLES / 'paper_A_observer'
    whole, stored = read_recording(bag, kind='torque')
    reports = []
    part, config = read_recording(bag, kind='torque', span=(50.0, 100.0),
                                  progress=lambda done, total: reports.append(done / total))
    assert max(reports) < 0.9 and config == stored
    start = whole.t[0] + 50.0
    inside = (whole.t >= start) & (whole.t <= start + 100.0)
    assert np.array_equal(part.t, whole.t[inside]) and part.t.size == 2001
    assert np.array_equal(part.twist, whole.twist[inside])
    assert np.array_equal(part.horizontal, whole.horizontal[inside])
    commands = (whole.command_t >= start) & (whole.command_t <= start + 100.0)
    in_force = np.flatnonzero(whole.command_t < start)[-1]
    assert np.array_equal(part.command_t, np.r_[whole.command_t[in_force],
                                                whole.command_t[commands]])
    assert np.array_equal(part.command, np.r_[whole.command[in_force],
                                              whole.command[commands]])
    proc = auv_domp('identify', str(bag), '--start', '1000')
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1
    assert 'no odometry from 1000 s after the first odometry sample' in proc.stderr
    proc = auv_domp('identify', str(bag), '--duration', 'nan')
    assert proc.returncode == 2 and "'nan' must be a finite number > 0" in proc.stderr


def _stamped(T, seconds: float):
    nanoseconds = round(seconds * 1e9)
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=nanoseconds // 10 ** 9, nanosec=nanoseconds % 10 ** 9), frame_id='odom')


def mission_bag(path, run, idle: float, gap: float = 5.0):
    """A mission's bag: ``idle`` s of a straight run at the recording's speed without a fin
    command, then (after ``gap`` s without odometry) the simulated excitation ``run``, then
    the idle run again; odometry and fin commands at the simulation's rate. Returns the
    excitation's start and end, s after the first odometry stamp."""
    from test_recording import STORE
    from auv_domp.recording.metadata import qos_profile
    from auv_domp.recording.writer import BagWriter
    T = STORE.types
    dt, u, drift = run.t[1] - run.t[0], run.u[0], run.pose[0]
    idle_t = np.arange(0.0, idle, dt)
    still = np.column_stack((u * idle_t, 0.2 * idle_t, 0 * idle_t))
    rows = [(idle_t, still - still[-1] + drift, np.tile([u, 0.0, 0.0], (idle_t.size, 1)),
             0 * idle_t)]
    start = idle + gap
    rows.append((start + run.t - run.t[0], run.pose,
                 np.column_stack((run.u, run.x[:, 2], run.x[:, 3])), run.delta))
    end = rows[-1][0][-1]
    rows.append((end + gap + idle_t, still + run.pose[-1], rows[0][2], 0 * idle_t))
    with BagWriter(path, custom_data={}) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        writer.add_topic('/rudder_angle', 'sensor_msgs/msg/JointState', [qos_profile(depth=0)])
        for t, pose, twist, delta in rows:
            for k in range(t.size):
                V = T['geometry_msgs/msg/Vector3']
                odom = T['nav_msgs/msg/Odometry'](
                    header=_stamped(T, t[k]), child_frame_id='base_link',
                    pose=T['geometry_msgs/msg/PoseWithCovariance'](
                        pose=T['geometry_msgs/msg/Pose'](
                            position=T['geometry_msgs/msg/Point'](x=pose[k, 0], y=pose[k, 1],
                                                                  z=0.0),
                            orientation=T['geometry_msgs/msg/Quaternion'](
                                x=0.0, y=0.0, z=np.sin(pose[k, 2] / 2),
                                w=np.cos(pose[k, 2] / 2))),
                        covariance=np.zeros(36)),
                    twist=T['geometry_msgs/msg/TwistWithCovariance'](
                        twist=T['geometry_msgs/msg/Twist'](
                            linear=V(x=twist[k, 0], y=twist[k, 1], z=0.0),
                            angular=V(x=0.0, y=0.0, z=twist[k, 2])),
                        covariance=np.zeros(36)))
                fin_angle = T['sensor_msgs/msg/JointState'](
                    header=_stamped(T, t[k]), name=['rudder'], position=np.array([delta[k]]),
                    velocity=np.zeros(0), effort=np.zeros(0))
                stamp = round(t[k] * 1e9)
                writer.write('/odom', bytes(STORE.serialize_cdr(odom, 'nav_msgs/msg/Odometry')),
                             stamp, stamp)
                writer.write('/rudder_angle', bytes(STORE.serialize_cdr(
                    fin_angle, 'sensor_msgs/msg/JointState')), stamp + 1, stamp + 1)
    return start, end


def test_a_recording_too_long_to_keep_is_identified_on_its_most_exciting_part(
        tmp_path, monkeypatch, capsys):
    # identify keeps at most exciting_part.MAX_SAMPLES odometry samples and commands (here
    # lowered to 280 s of the 20 Hz recording): a longer bag is read again for the part of
    # that many over which the commands move most, found in 10 s bins. The PRBS of
    # config/identification.yaml between two idle stretches gives the coefficients it gives
    # alone (test_identification.py's tolerances); a part asked for that holds more is
    # refused in one line.
    from auv_domp import exciting_part
    from auv_domp.cli.app import main
    from auv_domp.config import load_config
    from auv_domp.simulator import simulate
    params = Path(__file__).resolve().parents[1] / 'config' / 'identification.yaml'
    config = load_config(params).replace(sim__duration=250.0)
    start, end = mission_bag(tmp_path / 'mission', simulate(config), idle=150.0)
    monkeypatch.setattr(exciting_part, 'MAX_SAMPLES', 280 * 20 * 2)
    assert main(['identify', str(tmp_path / 'mission'), '--params', str(params), '--json']) == 0
    out, err = capsys.readouterr()
    part = json.loads(out)['part']
    assert part['duration_s'] == 280.0 and part['start_s'] <= start
    assert end <= part['start_s'] + part['duration_s']
    assert 'holds more than 11200 odometry samples and commands' in err
    assert f'its most exciting part: 280 s from {part["start_s"]:g} s after the first' in err
    c, true = json.loads(out)['coefficients'], config.plant_vehicle
    m33 = c['m33']['value']
    assert c['k']['value'] / m33 == pytest.approx(true.rudder_gain / true.m33, rel=0.03)
    assert c['d33']['value'] / m33 == pytest.approx(true.d33 / true.m33, rel=0.05)
    assert main(['identify', str(tmp_path / 'mission'), '--params', str(params), '--start',
                 '100']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'the part asked for holds more than 11200 odometry' in err


def test_a_flood_of_commands_is_bounded_like_odometry(tmp_path, monkeypatch):
    # A driver publishing the command at 100 Hz beside 10 Hz odometry: the limit counts the
    # commands kept too, so the part read holds at most that many messages in all.
    from test_recording import odometry
    from auv_domp import exciting_part
    from auv_domp.analysis import read_recording
    from auv_domp.recording.metadata import qos_profile
    with BagWriter(tmp_path / 'flood', custom_data={}) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        writer.add_topic('/rudder_torque', 'geometry_msgs/msg/WrenchStamped',
                         [qos_profile(depth=0)])
        for i in range(1000):  # 100 s
            writer.write('/odom', odometry(i), i * 10 ** 8, i * 10 ** 8)
            for k in range(10):
                writer.write('/rudder_torque', torque(i, 0.1 * k * (-1) ** i),
                             i * 10 ** 8 + k, i * 10 ** 8 + k)
    monkeypatch.setattr(exciting_part, 'MAX_SAMPLES', 2000)
    recording, _ = read_recording(tmp_path / 'flood', kind='torque')
    assert recording.part[1] == 10.0  # one bin: 1100 messages
    assert recording.t.size + recording.command.size <= 2000


def test_the_most_exciting_part_is_found_in_sparse_bins():
    # Bins hold only the 10 s that have messages: a stamp a century ahead (a hostile or
    # broken clock) is one more bin, not a century of them, and a part never spans more
    # messages (odometry and commands) than the limit; more in every bin is refused.
    from auv_domp import exciting_part
    from auv_domp.exciting_part import Activity, most_exciting
    activity = Activity()
    for k in range(600):  # 60 s at 10 Hz; the command moves from 20 to 40 s
        activity.odometry(1000.0 + 0.1 * k)
        activity.command('fin', 1000.0 + 0.1 * k, (-1.0) ** k if 200 <= k < 400 else 0.0)
    activity.odometry(1000.0 + 3.2e9)
    activity.command('torque', 1000.0 + 3.2e9, float('nan'))
    assert len(activity.bins) == 7 and activity.seen == {'fin': 600, 'torque': 1}
    assert [activity.bins[k][0] for k in sorted(activity.bins)] == [200] * 6 + [2]
    assert most_exciting(activity, 'fin', limit=400) == (20.0, 20.0)
    assert most_exciting(activity, 'fin', limit=600) == (20.0, 30.0)  # to 0 at 40 s
    assert most_exciting(activity, 'torque', limit=500) == (0.0, 20.0)  # the earliest of equals
    with pytest.raises(ValueError, match='more than 0 messages come in 10 s'):
        most_exciting(activity, 'fin', limit=0)
    # Stamps scattered over years make at most MAX_BINS bins.
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(exciting_part, 'MAX_BINS', 8)
        for k in range(100):
            activity.odometry(1000.0 + 1e6 * (k + 1))
    assert len(activity.bins) == 8


def test_a_sample_stamped_far_ahead_does_not_end_the_reading_of_a_part(tmp_path):
    # The reading of a part stops once odometry runs on past it (SPAN_BEYOND samples in a
    # row); one junk sample stamped 10^6 s ahead in the middle of the part does not stop it.
    from test_recording import odometry
    from auv_domp.analysis import read_recording
    from auv_domp.recording.metadata import qos_profile
    with BagWriter(tmp_path / 'junk', custom_data={}) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        writer.add_topic('/rudder_torque', 'geometry_msgs/msg/WrenchStamped',
                         [qos_profile(depth=0)])
        for i in range(3000):
            writer.write('/odom', odometry(i), i * 10 ** 8, i * 10 ** 8)
            writer.write('/rudder_torque', torque(i, 1.0), i * 10 ** 8 + 1, i * 10 ** 8 + 1)
            if i == 500:
                writer.write('/odom', odometry(10 ** 7), i * 10 ** 8 + 2, i * 10 ** 8 + 2)
    part, _ = read_recording(tmp_path / 'junk', kind='torque', span=(0.0, 100.0))
    assert part.t.size == 1001 and part.t[-1] == 100.0


def test_a_loop_topic_of_another_type_is_refused(tmp_path):
    from auv_domp.recording.metadata import qos_profile
    from auv_domp.recording.writer import BagWriter

    with BagWriter(tmp_path / 'wrong', custom_data={}) as writer:
        writer.add_topic('/odom', 'geometry_msgs/msg/WrenchStamped', [qos_profile(depth=0)])
        writer.write('/odom', torque(1, 1.0), 1, 1)
    proc = auv_domp('analyze', str(tmp_path / 'wrong'))
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1
    assert '/odom holds geometry_msgs/msg/WrenchStamped, not nav_msgs/msg/Odometry' in proc.stderr


def test_a_message_cut_short_is_named_in_one_line(tmp_path):
    # A payload shorter than its type (a damaged disk; the CDR readers raise CdrError).
    from test_recording import odometry
    from auv_domp.recording.metadata import qos_profile
    from auv_domp.recording.writer import BagWriter

    with BagWriter(tmp_path / 'damaged', custom_data={}) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        writer.add_topic('/rudder_torque', 'geometry_msgs/msg/WrenchStamped',
                         [qos_profile(depth=0)])
        writer.write('/odom', odometry(1)[:40], 1_500_000_000, 1_500_000_000)
        writer.write('/rudder_torque', torque(1, 1.0), 1_500_000_001, 1_500_000_001)
    for command in ('analyze', 'identify'):
        proc = auv_domp(command, str(tmp_path / 'damaged'))
        assert proc.returncode == 2 and proc.stderr.count('\n') == 1, proc.stderr
        assert 'the /odom message logged at 1.500000000 s is damaged' in proc.stderr


@pytest.mark.parametrize('end', [2000.0, 1999.5, 1995.0, 1990.2, 1200.0, 5.0])
def test_the_status_window_picks_the_status_all_statuses_give(end):
    # 2000 s of statuses at 1 Hz (the MPC's control steps at Ts = 1 s, some statuses
    # repeating a step, a few without stamps): the window keeps at most KEEP, and gives the
    # final status that the whole list gives, or says that a run cut long before its
    # statuses (1200 s, 5 s) needs them read again.
    from auv_domp.trace import final_diagnostics, StatusWindow
    rng = np.random.default_rng(3)
    statuses = []
    for k in range(2000):
        step = k - rng.integers(0, 2)
        statuses.append({'n': str(k)} if k % 97 == 5 else
                        {'n': str(k), 'step_stamp': f'{step + 0.25:.3f}'})
    window = StatusWindow()
    for status in statuses:
        window.add(status)
    assert len(window.statuses) <= StatusWindow.KEEP
    expected = final_diagnostics(statuses, end, 1.0)
    picked = window.final(end, 1.0)
    if end < 1900.0:
        assert picked is None
    else:
        assert picked == expected


def test_a_run_ending_before_its_dropped_statuses_reads_them_again(monkeypatch):
    # A window that keeps only the last status (a margin of -100 s drops every other one)
    # drops the status that describes the sample run's end: analyze reads the diagnostics
    # again and gives the figures printed at recording time.
    from auv_domp import analysis
    from auv_domp.trace import StatusWindow
    monkeypatch.setattr(StatusWindow, 'KEEP', 4)
    windows = []

    def narrow():
        windows.append(StatusWindow(margin=-100.0))
        return windows[-1]

    bag = SAMPLES / 'paper_A_observer'
    whole = analysis.read_run(bag).diagnostics  # 13 statuses: the window drops none
    monkeypatch.setattr(analysis, 'StatusWindow', narrow)
    run = analysis.read_run(bag)
    assert windows[0].final(run.t[-1], 1.0) is None  # it had to read them again
    assert run.diagnostics == whole
    printed = json.loads((bag / 'run_metrics.json').read_text())
    analyzed = analysis.run_metrics(run)
    for key in RUN_KEYS:
        assert analyzed[key] == printed[key], key


@pytest.mark.parametrize('end', [250.0, 240.0, 100.0, 0.5, 400.0])
def test_the_statuses_read_again_give_the_final_one_of_all(end):
    from auv_domp.analysis import _mpc_statuses, final_status
    from auv_domp.recording.reader import BagReader
    from auv_domp.trace import final_diagnostics
    reader = BagReader(SAMPLES / 'paper_A_observer')
    every = [s for m in reader.messages({'/diagnostics'}) for s in _mpc_statuses(reader, m)]
    assert final_status(reader, end, 1.0) == final_diagnostics(every, end, 1.0)
