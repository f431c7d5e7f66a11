"""Read auv_domp (and rosbag2) MCAP bags without a ROS graph, truncated files included.

:class:`BagReader` streams the records in file order, so a file cut by a crash is read up to
its last complete chunk (``truncated`` is then True), and decodes CDR payloads with
``mcap-ros2-support`` from the schemas embedded in the file. The records' framing and the
chunks' are read here (``struct`` and ``zstandard``), the few schema, channel and metadata
records by ``mcap``'s record classes: 1.9 us a message where ``mcap``'s stream reader, which
parses every message index too, took 8 us (tests compare every message with ``mcap``'s
indexed reader).
"""

from __future__ import annotations

from dataclasses import dataclass
from io import BytesIO
import os
from pathlib import Path
import struct
from typing import Any, BinaryIO, Callable, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import yaml
import zstandard

from auv_domp import safe_yaml
from auv_domp.recording.writer import BagError

MAGIC = b'\x89MCAP0\r\n'
PROGRESS_STEP = 1 << 20
"""Bytes read between two progress reports."""


MESSAGE = struct.Struct('<HIQQ')
"""A message record's channel id, sequence, log time and publish time (ns)."""
RECORD = struct.Struct('<BQ')
"""A record's opcode and length."""
CHUNK = struct.Struct('<QQQII')
"""A chunk's message start and end times, uncompressed size and CRC, compression length."""


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(BytesIO(body))


def _records(stream: BinaryIO, total: int) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of an MCAP file's records in file order, up to its footer: the
    records' framing only (the few schemas, channels and metadata are parsed by ``mcap``'s
    record classes, the chunks by :func:`_chunk_records`; about four times faster than its
    stream reader, which also parses every message index).

    Raises
    ------
    EOFError
        where the file ends inside a record (a file cut short).
    """
    if stream.read(len(MAGIC)) != MAGIC:
        raise McapError('not an MCAP file')
    while True:
        head = stream.read(RECORD.size)
        if len(head) < RECORD.size:
            raise EOFError('the file ends before its footer')
        opcode, length = RECORD.unpack(head)
        if length > total - stream.tell():
            raise EOFError(f'a record of {length} bytes runs past the end of the file')
        body = stream.read(length)
        yield opcode, body
        if opcode == Opcode.FOOTER:
            return


def _chunk_records(body: bytes) -> Iterator[tuple[int, bytes, int, int]]:
    """(opcode, data, start, end) of the records in a chunk record's body: each record's
    body is ``data[start:end]``."""
    _, _, size, _, length = CHUNK.unpack_from(body)
    offset = CHUNK.size
    compression = body[offset:offset + length].decode()
    offset += length
    (records,) = struct.unpack_from('<Q', body, offset)
    data = body[offset + 8:offset + 8 + records]
    if compression == 'zstd':
        data = zstandard.decompress(data, size)
    elif compression == 'lz4':
        import lz4.frame  # (not installed unless a bag needs it)
        data = lz4.frame.decompress(data)
    elif compression:
        raise McapError(f'unsupported chunk compression {compression!r}')
    offset, end = 0, len(data)
    while offset < end:
        opcode, length = RECORD.unpack_from(data, offset)
        offset += RECORD.size
        yield opcode, data, offset, offset + length
        offset += length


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
                for opcode, body in _records(stream, total):
                    if progress is not None and stream.tell() - reported >= PROGRESS_STEP:
                        reported = stream.tell()
                        progress(reported, total)
                    if opcode == Opcode.CHUNK:
                        inner = _chunk_records(body)
                    elif opcode == Opcode.METADATA:
                        record = Metadata.read(_stream(body))
                        self.metadata[record.name] = dict(record.metadata)
                        continue
                    elif opcode == Opcode.FOOTER:
                        self.truncated = False
                        continue
                    else:
                        inner = ((opcode, body, 0, len(body)),)
                    for opcode, data, start, end in inner:
                        if opcode == Opcode.MESSAGE:
                            channel_id, _, log_time, publish_time = MESSAGE.unpack_from(
                                data, start)
                            channel = by_id[channel_id]
                            if topics is None or channel.topic in topics:
                                yield BagMessage(channel.topic, self.types[channel.topic],
                                                 log_time, publish_time,
                                                 data[start + MESSAGE.size:end])
                        elif opcode == Opcode.SCHEMA:
                            schema = Schema.read(_stream(data[start:end]))
                            self.schemas[schema.id] = schema
                        elif opcode == Opcode.CHANNEL:
                            channel = Channel.read(_stream(data[start:end]))
                            by_id[channel.id] = channel
                            schema = self.schemas.get(channel.schema_id)
                            self.channels[channel.topic] = dict(channel.metadata)
                            self.types[channel.topic] = schema.name if schema else ''
            except (McapError, EOFError, ValueError, KeyError, struct.error,
                    zstandard.ZstdError) as err:
                # A cut file ends inside a record (or a damaged chunk does not decompress):
                # what came before it is complete.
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
