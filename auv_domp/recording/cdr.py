"""The few fields the analysis needs, read straight from CDR payloads.

The bag analysis of a long recording spends its time decoding: ``mcap-ros2-support`` builds
every field of every message as Python objects (50 us for an Odometry message, covariances
included), ``rosbags`` 27 us. The readers here take only the numbers a trace needs with
``struct`` at offsets computed from the string lengths (1-2 us: the header and the fields
after it in one precompiled layout each), for the four message types
of the loop, in either byte order (the encapsulation header says which). Each returns a tuple
of floats; :mod:`test.test_cdr` checks them against ``mcap-ros2-support`` message by message.

Layouts follow the OMG CDR rules ROS 2 uses (XCDR1, plain encapsulation): every primitive
aligned to its size, counted from the byte after the 4-byte encapsulation header.
"""

from __future__ import annotations

import struct

ENCAPSULATION = 4
"""Bytes of the encapsulation header before the payload proper."""


class CdrError(ValueError):
    """A payload too short for the message it claims to be."""


class _Cursor:
    """Reads aligned primitives from one payload."""

    def __init__(self, data: bytes) -> None:
        if len(data) < ENCAPSULATION + 8:
            raise CdrError(f'a CDR payload of {len(data)} bytes is too short')
        self.data = data
        self.order = '<' if data[1] & 1 else '>'
        self.offset = ENCAPSULATION

    def _align(self, size: int) -> None:
        self.offset += -(self.offset - ENCAPSULATION) % size

    def doubles(self, n: int) -> tuple[float, ...]:
        self._align(8)
        try:
            values = struct.unpack_from(f'{self.order}{n}d', self.data, self.offset)
        except struct.error as err:
            raise CdrError(str(err)) from None
        self.offset += 8 * n
        return values

    def uint32(self) -> int:
        self._align(4)
        try:
            (value,) = struct.unpack_from(f'{self.order}I', self.data, self.offset)
        except struct.error as err:
            raise CdrError(str(err)) from None
        self.offset += 4
        return value

    def string(self) -> str:
        length = self.uint32()  # the terminating NUL included
        raw = self.data[self.offset:self.offset + length]
        if len(raw) < length:
            raise CdrError('a string runs past the end of the payload')
        self.offset += length
        return raw[:-1].decode('utf-8', 'replace')

    def skip_string(self) -> None:
        length = self.uint32()
        self.offset += length
        if self.offset > len(self.data):
            raise CdrError('a string runs past the end of the payload')

    def stamp(self) -> float:
        """A std_msgs/Header's stamp (s), skipping its frame_id."""
        sec_bits = self.uint32()
        nanosec = self.uint32()
        sec = sec_bits - (1 << 32) if sec_bits >= 1 << 31 else sec_bits  # int32
        self.skip_string()
        return sec + nanosec * 1e-9


_HEADER = {order: struct.Struct(order + 'iII') for order in '<>'}
"""A std_msgs/Header's stamp (int32 s, uint32 ns) and its frame_id's length."""
_LENGTH = {order: struct.Struct(order + 'I') for order in '<>'}
_VECTOR_PAIR = {order: struct.Struct(order + '6d') for order in '<>'}
_POSE_TWIST = {order: struct.Struct(order + '7d288x6d') for order in '<>'}
"""An Odometry's pose, its covariance (36 doubles, skipped) and its twist."""


def _header(data: bytes) -> tuple[str, float, int]:
    """The byte order, a leading Header's stamp (s) and the offset after its frame_id."""
    if len(data) < ENCAPSULATION + 8:
        raise CdrError(f'a CDR payload of {len(data)} bytes is too short')
    order = '<' if data[1] & 1 else '>'
    sec, nanosec, length = _unpack(_HEADER[order], data, ENCAPSULATION)
    offset = ENCAPSULATION + 12 + length
    if offset > len(data):
        raise CdrError('a string runs past the end of the payload')
    return order, sec + nanosec * 1e-9, offset


def _unpack(layout: struct.Struct, data: bytes, offset: int) -> tuple:
    try:
        return layout.unpack_from(data, offset)
    except struct.error as err:
        raise CdrError(str(err)) from None


def _aligned(offset: int, size: int) -> int:
    return offset + -(offset - ENCAPSULATION) % size


def odometry(data: bytes) -> tuple[float, ...]:
    """nav_msgs/Odometry: (stamp, px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz)."""
    order, stamp, offset = _header(data)
    offset = _aligned(offset, 4)
    (length,) = _unpack(_LENGTH[order], data, offset)  # child_frame_id
    offset += 4 + length
    if offset > len(data):
        raise CdrError('a string runs past the end of the payload')
    return (stamp, *_unpack(_POSE_TWIST[order], data, _aligned(offset, 8)))


def vector_pair_stamped(data: bytes) -> tuple[float, ...]:
    """geometry_msgs/WrenchStamped or TwistStamped: (stamp, force/linear xyz, torque/angular
    xyz)."""
    order, stamp, offset = _header(data)
    return (stamp, *_unpack(_VECTOR_PAIR[order], data, _aligned(offset, 8)))


def joint_state(data: bytes) -> tuple[float, list[str], tuple[float, ...]]:
    """sensor_msgs/JointState: (stamp, names, positions); velocities and efforts unread."""
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    names = [cursor.string() for _ in range(cursor.uint32())]
    count = cursor.uint32()
    if count > (len(data) - cursor.offset) // 8:
        raise CdrError(f'a position array of {count} values runs past the end of the payload')
    return stamp, names, cursor.doubles(count)
