"""rosbag2 Jazzy bag metadata (version 9): ``metadata.yaml`` and the embedded record.

Key order and shapes follow rosbag2_storage's YAML encoder for version 9: QoS profiles are a
YAML sequence of maps with string enums in ``metadata.yaml`` and a YAML string in the MCAP
channel metadata; the MCAP ``rosbag2`` metadata record holds the inner mapping without the
``rosbag2_bagfile_information`` key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

VERSION = 9
ROS_DISTRO = 'jazzy'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
"""An infinite QoS duration as rosbag2 writes it."""


def qos_profile(reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'unknown', depth: int = 0) -> dict[str, Any]:
    """One offered QoS profile in rosbag2's map form (the graph reports history unknown)."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': dict(INFINITE), 'lifespan': dict(INFINITE),
            'liveliness': 'automatic', 'liveliness_lease_duration': dict(INFINITE),
            'avoid_ros_namespace_conventions': False}


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """The QoS list as the YAML string of the MCAP channel metadata ``offered_qos_profiles``."""
    return yaml.safe_dump(profiles, sort_keys=False) if profiles else ''


@dataclass
class TopicInfo:
    """What the metadata says of one topic."""

    name: str
    type: str
    type_hash: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    message_count: int = 0


def bag_information(topics: list[TopicInfo], files: list[dict[str, Any]],
                    custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """The inner ``rosbag2_bagfile_information`` mapping.

    ``files`` holds ``path``, ``start`` and ``end`` (log times, ns) and ``message_count``.
    """
    starts = [f['start'] for f in files if f['message_count']]
    ends = [f['end'] for f in files if f['message_count']]
    start, end = (min(starts), max(ends)) if starts else (0, 0)
    return {
        'version': VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(t.message_count for t in topics),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                                'offered_qos_profiles': t.offered_qos_profiles,
                                'type_description_hash': t.type_hash},
             'message_count': t.message_count} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [{'path': f['path'],
                   'starting_time': {'nanoseconds_since_epoch': f['start']},
                   'duration': {'nanoseconds': f['end'] - f['start']},
                   'message_count': f['message_count']} for f in files],
        'custom_data': dict(custom_data or {}),
        'ros_distro': ROS_DISTRO,
    }


def metadata_yaml(information: dict[str, Any]) -> str:
    """Text of ``metadata.yaml``."""
    return yaml.safe_dump({'rosbag2_bagfile_information': information}, sort_keys=False)
