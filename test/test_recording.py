"""Bags written by auv_domp, read back by two independent readers; truncation and recovery.

Messages are serialized with rosbags' own CDR serializer, so neither the writing nor the
checking side depends on rclpy.
"""

from pathlib import Path
import shutil

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
import yaml

from auv_domp.recording import definitions
from auv_domp.recording.metadata import qos_profile
from auv_domp.recording.reader import BagReader
from auv_domp.recording.recover import recover
from auv_domp.recording.writer import BagError, BagWriter

STORE = get_typestore(Stores.ROS2_JAZZY)
TYPES = ['nav_msgs/msg/Odometry', 'geometry_msgs/msg/WrenchStamped',
         'geometry_msgs/msg/TwistStamped', 'nav_msgs/msg/Path',
         'diagnostic_msgs/msg/DiagnosticArray']


def odometry(i: int) -> bytes:
    T = STORE.types
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=i // 10, nanosec=(i % 10) * 100_000_000), frame_id='odom')
    pose = T['geometry_msgs/msg/Pose'](
        position=T['geometry_msgs/msg/Point'](x=float(i), y=2.0 * i, z=0.0),
        orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    import numpy as np
    msg = T['nav_msgs/msg/Odometry'](
        header=header, child_frame_id='base_link',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](
            twist=T['geometry_msgs/msg/Twist'](
                linear=T['geometry_msgs/msg/Vector3'](x=2.5, y=0.1, z=0.0),
                angular=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=-0.01)),
            covariance=np.zeros(36)))
    return bytes(STORE.serialize_cdr(msg, 'nav_msgs/msg/Odometry'))


def write_bag(bag_dir: Path, count: int, chunk_size: int = 64 * 1024) -> None:
    with BagWriter(bag_dir, custom_data={'note': 'test'}, chunk_size=chunk_size) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
        for i in range(count):
            writer.write('/odom', odometry(i), log_time=i * 100_000_000,
                         publish_time=i * 100_000_000 + 5)


@pytest.mark.parametrize('type_name', TYPES)
def test_definitions_have_every_nested_type_once(type_name):
    text = definitions.full_text(type_name)
    names = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert len(names) == len(set(names))
    assert definitions.type_hash(type_name).startswith('RIHS01_')


def test_rosbags_reads_the_bag_and_checks_the_type_hash(tmp_path):
    write_bag(tmp_path / 'bag', 50)
    with AnyReader([tmp_path / 'bag'], default_typestore=STORE) as reader:
        assert reader.message_count == 50
        xs = [reader.deserialize(raw, conn.msgtype).pose.pose.position.x
              for conn, _, raw in reader.messages()]
    assert xs == [float(i) for i in range(50)]


def test_mcap_reader_decodes_with_the_embedded_schema(tmp_path):
    write_bag(tmp_path / 'bag', 50)
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = list(reader.iter_decoded_messages())
        summary = reader.get_summary()
    assert summary.statistics.message_count == 50
    schema, channel, message, msg = decoded[7]
    assert (schema.name, schema.encoding, channel.message_encoding) == (
        'nav_msgs/msg/Odometry', 'ros2msg', 'cdr')
    assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
    assert msg.pose.pose.position.y == 14.0 and message.publish_time == 700_000_005


def test_metadata_yaml_is_rosbag2_jazzy_version_9(tmp_path):
    write_bag(tmp_path / 'bag', 20)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert (info['version'], info['storage_identifier'], info['ros_distro']) == (9, 'mcap',
                                                                                 'jazzy')
    assert info['duration'] == {'nanoseconds': 1_900_000_000}
    assert info['message_count'] == 20
    topic = info['topics_with_message_count'][0]
    assert topic['message_count'] == 20
    meta = topic['topic_metadata']
    assert meta['name'] == '/odom' and meta['serialization_format'] == 'cdr'
    assert meta['type_description_hash'] == definitions.type_hash('nav_msgs/msg/Odometry')
    assert isinstance(meta['offered_qos_profiles'], list)
    assert meta['offered_qos_profiles'][0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert info['files'][0]['path'] == 'bag_0.mcap' and info['relative_file_paths'] == [
        'bag_0.mcap']
    assert info['custom_data'] == {'note': 'test'}


def test_truncated_file_keeps_complete_chunks_and_recovers(tmp_path):
    write_bag(tmp_path / 'full', 400, chunk_size=8 * 1024)
    data = (tmp_path / 'full' / 'full_0.mcap').read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])
    reader = BagReader(cut)
    kept = list(reader.messages())
    assert reader.truncated and 0 < len(kept) < 400
    assert [m.log_time for m in kept] == [i * 100_000_000 for i in range(len(kept))]
    with pytest.raises(Exception):
        with AnyReader([cut], default_typestore=STORE):
            pass
    result = recover(cut)
    assert result == {'messages': len(kept), 'truncated': True, 'changed': True,
                      'path': str(cut)}
    assert (cut / 'cut_0.mcap.damaged').is_file()
    with AnyReader([cut], default_typestore=STORE) as reader:
        assert reader.message_count == len(kept)
        assert len(list(reader.messages())) == len(kept)


def _mcap_messages(path):
    """What mcap's stream reader gives of a file, whole or cut: (topic, log time, publish
    time, payload) of each message up to where it ends."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    channels, messages = {}, []
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    messages.append((channels[record.channel_id], record.log_time,
                                     record.publish_time, record.data))
        except Exception:  # noqa: BLE001 - the cut
            pass
    return messages


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none', 'unchunked'])
def test_the_reader_gives_the_messages_mcap_gives_whole_and_cut(tmp_path, compression):
    # BagReader frames the records and the chunks itself (mcap's stream reader parses every
    # message index too: 4 times slower). Every message of a file, and of the file cut at
    # any of a dozen places (a killed recorder), is the one mcap's reader gives.
    from mcap.writer import CompressionType, Writer
    path = tmp_path / 'bag.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=4096, use_chunking=compression != 'unchunked',
                        compression=CompressionType.NONE if compression in ('none', 'unchunked')
                        else CompressionType[compression.upper()])
        writer.start()
        schema = writer.register_schema('nav_msgs/msg/Odometry', 'ros2msg', b'')
        channels = [writer.register_channel(topic, 'cdr', schema)
                    for topic in ('/odom', '/other')]
        for i in range(300):
            writer.add_message(channels[i % 2], log_time=i, publish_time=i + 7,
                               data=odometry(i), sequence=i)
        writer.finish()
    data = path.read_bytes()
    reader = BagReader(path)
    ours = [(m.topic, m.log_time, m.publish_time, m.data) for m in reader.messages()]
    assert ours == _mcap_messages(path) and len(ours) == 300 and not reader.truncated
    for k in range(1, 13):
        cut = tmp_path / f'cut{k}.mcap'
        cut.write_bytes(data[:len(data) * k // 13])
        reader = BagReader(cut)
        assert [(m.topic, m.log_time, m.publish_time, m.data)
                for m in reader.messages()] == _mcap_messages(cut)
        assert reader.truncated


def test_recover_leaves_a_complete_bag_alone_and_refuses_an_empty_file(tmp_path):
    write_bag(tmp_path / 'full', 40)
    before = (tmp_path / 'full' / 'full_0.mcap').read_bytes()
    assert recover(tmp_path / 'full') == {'messages': 40, 'truncated': False,
                                          'changed': False, 'path': str(tmp_path / 'full')}
    assert (tmp_path / 'full' / 'full_0.mcap').read_bytes() == before
    assert sorted(p.name for p in (tmp_path / 'full').iterdir()) == ['full_0.mcap',
                                                                     'metadata.yaml']
    # Complete but without metadata.yaml: rewritten, nothing kept as damaged.
    (tmp_path / 'full' / 'metadata.yaml').unlink()
    assert recover(tmp_path / 'full')['changed']
    assert sorted(p.name for p in (tmp_path / 'full').iterdir()) == ['full_0.mcap',
                                                                     'metadata.yaml']
    stub = tmp_path / 'stub'
    stub.mkdir()
    (stub / 'stub_0.mcap').write_bytes(before[:100])
    with pytest.raises(BagError, match='nothing to recover'):
        recover(stub)
    assert (stub / 'stub_0.mcap').is_file()


def test_writer_refuses_an_existing_bag_and_an_unwritable_path(tmp_path):
    write_bag(tmp_path / 'bag', 1)
    with pytest.raises(BagError, match='a bag is already there'):
        BagWriter(tmp_path / 'bag')
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    with pytest.raises(BagError, match='cannot write the bag'):
        BagWriter(blocker / 'bag')


def test_reader_errors_name_the_path(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        BagReader(tmp_path / 'absent')
    (tmp_path / 'text.mcap').write_text('hello')
    with pytest.raises(BagError, match='not an MCAP file'):
        BagReader(tmp_path / 'text.mcap')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap file'):
        BagReader(tmp_path / 'empty')
    shutil.rmtree(tmp_path / 'empty')


class FillingDisk:
    """A file that takes ``room`` bytes and then fails like a full disk (ENOSPC), writing
    the part of the last call that still fits, as a real file system does."""

    def __init__(self, path, room):
        self._file, self.room = open(path, 'wb'), room

    def write(self, data):
        data = bytes(data)
        if len(data) > self.room:
            self._file.write(data[:self.room])
            self._file.flush()
            self.room = 0
            import errno
            raise OSError(errno.ENOSPC, 'No space left on device')
        self.room -= len(data)
        return self._file.write(data)

    def __getattr__(self, name):
        return getattr(self._file, name)


def test_a_full_disk_stops_the_writer_with_a_readable_recoverable_bag(tmp_path, monkeypatch):
    import auv_domp.recording.writer as writer_module
    monkeypatch.setattr(writer_module, 'open',
                        lambda path, mode: FillingDisk(path, 200_000), raising=False)
    bag = tmp_path / 'full'
    writer = BagWriter(bag, chunk_size=16 * 1024)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [qos_profile(depth=0)])
    written = 0
    with pytest.raises(BagError, match='No space left on device') as err:
        for i in range(100_000):
            writer.write('/odom', odometry(i), log_time=i * 100_000_000, publish_time=i)
            written += 1
    assert 'auv-domp recover' in str(err.value) and str(bag) in str(err.value)
    with pytest.raises(BagError):  # and it stays stopped
        writer.write('/odom', odometry(0), log_time=0, publish_time=0)
    writer.close()                 # never raises
    monkeypatch.undo()
    reader = BagReader(bag)
    kept = [m.data for m in reader.messages()]
    assert reader.truncated and 0.8 * written < len(kept) <= written
    assert kept == [odometry(i) for i in range(len(kept))]   # every kept message intact
    assert recover(bag)['messages'] == len(kept)
    assert len(list(BagReader(bag).messages())) == len(kept)


def test_recover_without_room_leaves_the_original_and_succeeds_once_there_is(tmp_path,
                                                                             monkeypatch):
    # recover writes beside and puts the bag in place only once complete: a full disk must
    # not leave a half-written file for a second recover to take for the bag (and rename it
    # over the kept original).
    import auv_domp.recording.writer as writer_module
    write_bag(tmp_path / 'full', 400, chunk_size=8 * 1024)
    data = (tmp_path / 'full' / 'full_0.mcap').read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])
    monkeypatch.setattr(writer_module, 'open',
                        lambda path, mode: FillingDisk(path, 4_000), raising=False)
    with pytest.raises(BagError, match='the original is unchanged'):
        recover(cut)
    assert sorted(p.name for p in cut.iterdir()) == ['cut_0.mcap']
    assert (cut / 'cut_0.mcap').read_bytes() == data[:len(data) // 2]
    monkeypatch.undo()
    result = recover(cut)
    assert result['changed'] and result['messages'] > 0
    assert sorted(p.name for p in cut.iterdir()) == ['cut_0.mcap', 'cut_0.mcap.damaged',
                                                     'metadata.yaml']
    with AnyReader([cut], default_typestore=STORE) as reader:
        assert reader.message_count == result['messages']
