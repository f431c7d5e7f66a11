"""Read auv_domp (and rosbag2) MCAP bags without a ROS graph, truncated files included.

:class:`BagReader` streams the records in file order, so a file cut by a crash is read up to
its last complete chunk (``truncated`` is then True), and decodes CDR payloads with
``mcap-ros2-support`` from the schemas embedded in the file.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import struct
from typing import Any, Callable, Iterator

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import yaml

from auv_domp import safe_yaml
from auv_domp.recording.writer import BagError

MAGIC = b'\x89MCAP0\r\n'
PROGRESS_STEP = 1 << 20
"""Bytes read between two progress reports."""


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag: topic, type, times (ns) and the serialized CDR payload."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes


def resolve(path: str | Path) -> Path:
    """The MCAP file of a bag directory (or the file itself).

    Raises
    ------
    BagError
        when the path does not exist, holds no MCAP file, or is not an MCAP file.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag (a bag directory or an .mcap file)')
    if path.is_dir():
        candidates = []
        meta = path / 'metadata.yaml'
        if meta.is_file():
            try:
                info = safe_yaml.load(safe_yaml.read(meta))['rosbag2_bagfile_information']
                candidates = [path / p for p in info.get('relative_file_paths', [])]
            except (yaml.YAMLError, OSError, UnicodeDecodeError, KeyError, TypeError):
                candidates = []
        candidates = [c for c in candidates if c.is_file()] or sorted(path.glob('*.mcap'))
        if not candidates:
            raise BagError(f'{path}: no .mcap file in this directory')
        path = candidates[0]
    with open(path, 'rb') as stream:
        if stream.read(len(MAGIC)) != MAGIC:
            raise BagError(f'{path}: not an MCAP file')
    return path


class BagReader:
    """Stream the messages of a bag.

    Attributes (valid after iterating)
    ----------
    truncated : the file ended before its summary (a killed recorder).
    error : what stopped the reading of a truncated file ('' otherwise).
    channels : topic -> channel metadata (``offered_qos_profiles``, ``topic_type_hash``).
    types : topic -> message type.
    metadata : MCAP metadata records by name.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = resolve(path)
        self.truncated = False
        self.error = ''
        self.channels: dict[str, dict[str, str]] = {}
        self.types: dict[str, str] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.schemas: dict[int, Schema] = {}
        self._decoders: dict[int, Any] = {}
        self._factory = DecoderFactory()

    def messages(self, topics: set[str] | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Iterator[BagMessage]:
        """Yield the messages in file order (log-time order for an auv_domp recording).

        ``progress(done, total)`` is called with the bytes read of the file's size, at most
        once per ``PROGRESS_STEP`` bytes and once at the end.
        """
        by_id: dict[int, Channel] = {}
        self.truncated = True
        total = os.path.getsize(self.path)
        reported = 0
        with open(self.path, 'rb') as stream:
            try:
                for record in StreamReader(stream, skip_magic=False).records:
                    if progress is not None and stream.tell() - reported >= PROGRESS_STEP:
                        reported = stream.tell()
                        progress(reported, total)
                    if isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        by_id[record.id] = record
                        schema = self.schemas.get(record.schema_id)
                        self.channels[record.topic] = dict(record.metadata)
                        self.types[record.topic] = schema.name if schema else ''
                    elif isinstance(record, Message):
                        channel = by_id[record.channel_id]
                        if topics is None or channel.topic in topics:
                            yield BagMessage(channel.topic, self.types[channel.topic],
                                             record.log_time, record.publish_time, record.data)
                    elif isinstance(record, Metadata):
                        self.metadata[record.name] = dict(record.metadata)
                    elif isinstance(record, Footer):
                        self.truncated = False
            except (McapError, EOFError, ValueError, KeyError, struct.error) as err:
                # A cut file ends inside a record: what came before it is complete.
                self.truncated = True
                self.error = str(err)
        if progress is not None:
            progress(total, total)

    def read_metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP metadata records by name without reading the messages: through the
        summary's index of a complete file, else (a file cut short) by streaming its records
        up to where it ends. Also sets :attr:`metadata`."""
        with open(self.path, 'rb') as stream:
            try:
                records = list(SeekingReader(stream).iter_metadata())
            except (McapError, EOFError, ValueError, KeyError, struct.error, StopIteration):
                stream.seek(0)
                records = []
                try:
                    for record in StreamReader(stream, skip_magic=False).records:
                        if isinstance(record, Metadata):
                            records.append(record)
                except (McapError, EOFError, ValueError, KeyError, struct.error):
                    pass  # the cut: the records before it are kept
        self.metadata.update({r.name: dict(r.metadata) for r in records})
        return self.metadata

    def decode(self, message: BagMessage) -> Any:
        """Decode a message's CDR payload with its embedded schema (a SimpleNamespace)."""
        schema = next(s for s in self.schemas.values() if s.name == message.type)
        decoder = self._decoders.get(schema.id)
        if decoder is None:
            decoder = self._decoders[schema.id] = self._factory.decoder_for('cdr', schema)
        return decoder(message.data)
