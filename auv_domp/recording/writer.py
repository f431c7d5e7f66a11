"""Write a rosbag2 MCAP bag directory from serialized CDR messages.

:class:`BagWriter` writes ``<dir>/<dir name>_0.mcap`` with profile ``ros2``, ``ros2msg``
schemas (full concatenated text), ``cdr`` channels carrying ``offered_qos_profiles`` and
``topic_type_hash``, small zstd chunks (so a killed recorder keeps all but its last chunk),
and on :meth:`BagWriter.close` the summary, the embedded ``rosbag2`` metadata record and
``metadata.yaml`` beside the file. When the disk fills up, :meth:`BagWriter.write` raises
:class:`BagError` and the file keeps its complete chunks (readable, recoverable).
"""

from __future__ import annotations

from pathlib import Path
import tempfile
from typing import Any

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
import yaml

from auv_domp.recording import definitions
from auv_domp.recording.metadata import (bag_information, metadata_yaml, qos_yaml, TopicInfo)

CHUNK_SIZE = 64 * 1024
"""Bytes per MCAP chunk: at the loop's rates about two seconds of sim time per chunk."""

LIBRARY = 'auv_domp'


class BagError(OSError):
    """The bag cannot be written or read; the message names the path and the problem."""


EARLY_CUSTOM_DATA = 'auv_domp.custom_data'
"""Name of the MCAP metadata record that holds ``custom_data`` from the file's start."""


def check_target(bag_dir: str | Path) -> Path:
    """Make sure a new bag can be written at ``bag_dir``, as ``ros2 bag record -o`` does
    before recording: the path is new or an empty directory, and writable (created here).

    Raises
    ------
    BagError
        naming the path and what is wrong with it.
    """
    bag_dir = Path(bag_dir)
    if bag_dir.exists() and not bag_dir.is_dir():
        raise BagError(f'{bag_dir}: exists and is not a directory; choose a new bag path')
    if bag_dir.is_dir():
        entries = sorted(p.name for p in bag_dir.iterdir())
        if entries:
            shown = ', '.join(entries[:3]) + (', ...' if len(entries) > 3 else '')
            raise BagError(f'{bag_dir}: already exists and holds {shown}; a bag needs a new '
                           'or empty directory')
    try:
        bag_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=bag_dir):
            pass
    except OSError as err:
        raise BagError(f'{bag_dir}: cannot write the bag there ({err.strerror})') from None
    return bag_dir


def storage_file(bag_dir: Path) -> Path:
    """The MCAP file of a bag directory as rosbag2 names it: ``<dir>/<dir name>_0.mcap``."""
    return bag_dir / f'{bag_dir.name}_0.mcap'


class BagWriter:
    """A bag directory being written.

    Parameters
    ----------
    bag_dir : folder to create; refused when it already holds a bag.
    custom_data : strings stored in the metadata (``custom_data``), for example the run's
        parameters.
    chunk_size : bytes per MCAP chunk.
    file_name : name of the MCAP file, default rosbag2's ``<dir name>_0.mcap``.
    """

    def __init__(self, bag_dir: str | Path, custom_data: dict[str, str] | None = None,
                 chunk_size: int = CHUNK_SIZE, file_name: str | None = None) -> None:
        self.bag_dir = Path(bag_dir)
        self.path = self.bag_dir / file_name if file_name else storage_file(self.bag_dir)
        if (self.path.exists() or (self.bag_dir / 'metadata.yaml').exists()
                or (self.bag_dir.is_dir() and any(self.bag_dir.glob('*.mcap')))):
            raise BagError(f'{self.bag_dir}: a bag is already there; choose another path')
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            # The mcap Writer flushes this stream after every chunk, so a finished chunk
            # reaches the file at once.
            self._stream = open(self.path, 'wb')
        except OSError as err:
            raise BagError(f'{self.bag_dir}: cannot write the bag ({err.strerror})') from None
        self.custom_data = dict(custom_data or {})
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile=Profile.ROS2, library=LIBRARY)
        if self.custom_data:
            # At the start too: a recording cut short (a killed vehicle's disk) never gets
            # the rosbag2 record written at close, and its parameters would be lost.
            self._writer.add_metadata(EARLY_CUSTOM_DATA, self.custom_data)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self._start: int | None = None
        self._end = 0
        self.closed = False
        self.failed: str | None = None  # why writing stopped (disk full), else None

    def add_topic(self, topic: str, type_name: str,
                  offered_qos_profiles: list[dict[str, Any]], definition: str | None = None,
                  type_hash: str | None = None) -> None:
        """Register a topic (absolute name, ``pkg/msg/Type``) before its first message.

        ``definition`` and ``type_hash`` default to the installed ones of ``type_name``; a
        recovery passes those of the damaged file instead.
        """
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            text = definitions.full_text(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SchemaEncoding.ROS2, data=text.encode())
        info = TopicInfo(topic, type_name,
                         definitions.type_hash(type_name) if type_hash is None else type_hash,
                         list(offered_qos_profiles))
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding=MessageEncoding.CDR, schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': qos_yaml(info.offered_qos_profiles),
                      'topic_type_hash': info.type_hash})
        self.topics[topic] = info

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int) -> None:
        """Add one serialized message; times in nanoseconds.

        Raises
        ------
        BagError
            when the file cannot take more (disk full, I/O error). The bag then keeps every
            chunk completed before; :meth:`close` finishes what it can without raising, and
            ``auv-domp recover`` rebuilds the summary when it could not be written.
        """
        if self.failed is not None:
            raise BagError(self.failed)
        try:
            self._writer.add_message(self._channels[topic], log_time=log_time, data=data,
                                     publish_time=publish_time, sequence=0)
        except OSError as err:
            count = sum(t.message_count for t in self.topics.values())
            self.failed = (f'{self.path}: writing failed ({err.strerror or err}) after {count} '
                           f'messages; the complete chunks before it are kept: run '
                           f'"auv-domp recover {self.bag_dir}"')
            raise BagError(self.failed) from None
        self.topics[topic].message_count += 1
        self._start = log_time if self._start is None else min(self._start, log_time)
        self._end = max(self._end, log_time)

    def information(self) -> dict[str, Any]:
        """The bag metadata as it stands (see :mod:`auv_domp.recording.metadata`)."""
        count = sum(t.message_count for t in self.topics.values())
        files = [{'path': self.path.name, 'start': self._start or 0, 'end': self._end,
                  'message_count': count}]
        return bag_information(list(self.topics.values()), files, self.custom_data)

    def close(self) -> dict[str, Any]:
        """Write summary, embedded metadata and ``metadata.yaml``; safe to call twice."""
        if self.closed:
            return self.information()
        self.closed = True
        information = self.information()
        try:
            if self.failed is None:
                self._writer.add_metadata('rosbag2', {
                    'serialized_metadata': yaml.safe_dump(information, sort_keys=False)})
                self._writer.finish()
            self._stream.close()
            (self.bag_dir / 'metadata.yaml').write_text(metadata_yaml(information))
        except OSError as err:
            # Disk full at the end: the chunks already in the file stay readable; the summary
            # and metadata.yaml can be rebuilt by recover once there is room.
            self.failed = self.failed or f'{self.path}: closing failed ({err.strerror or err})'
            try:
                self._stream.close()
            except OSError:
                pass
        return information

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
