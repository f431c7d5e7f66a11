"""The few fields the analysis needs, read straight from CDR payloads.

The bag analysis of a long recording spends its time decoding: ``mcap-ros2-support`` builds
every field of every message as Python objects (50 us for an Odometry message, covariances
included), ``rosbags`` 27 us. The readers here take only the numbers a trace needs with
``struct`` at offsets computed from the string lengths (2-4 us), for the four message types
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


def odometry(data: bytes) -> tuple[float, ...]:
    """nav_msgs/Odometry: (stamp, px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz)."""
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    cursor.skip_string()  # child_frame_id
    pose = cursor.doubles(7)
    cursor.doubles(36)  # pose covariance
    twist = cursor.doubles(6)
    return (stamp, *pose, *twist)


def vector_pair_stamped(data: bytes) -> tuple[float, ...]:
    """geometry_msgs/WrenchStamped or TwistStamped: (stamp, force/linear xyz, torque/angular
    xyz)."""
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    return (stamp, *cursor.doubles(6))


def joint_state(data: bytes) -> tuple[float, list[str], tuple[float, ...]]:
    """sensor_msgs/JointState: (stamp, names, positions); velocities and efforts unread."""
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    names = [cursor.string() for _ in range(cursor.uint32())]
    count = cursor.uint32()
    if count > (len(data) - cursor.offset) // 8:
        raise CdrError(f'a position array of {count} values runs past the end of the payload')
    return stamp, names, cursor.doubles(count)
