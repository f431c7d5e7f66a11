"""Rebuild a bag whose recorder was killed: summary, embedded metadata and metadata.yaml.

Everything in the complete chunks of the damaged file is kept (a killed recorder loses at most
its last, unfinished chunk). The damaged file is kept beside as ``<name>.mcap.damaged``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from auv_domp.recording.reader import BagReader, resolve
from auv_domp.recording.writer import BagWriter


def recover(bag: str | Path) -> dict[str, Any]:
    """Rewrite the bag at ``bag`` (directory or .mcap) from what its file holds.

    Returns
    -------
    dict with ``messages`` (count kept), ``truncated`` (whether the file was cut) and
    ``path`` (the rewritten bag directory).
    """
    source = resolve(bag)
    bag_dir = source.parent
    damaged = source.with_name(source.name + '.damaged')
    source.rename(damaged)
    (bag_dir / 'metadata.yaml').unlink(missing_ok=True)
    reader = BagReader(damaged)
    messages = list(reader.messages())
    custom = {}
    rosbag2 = reader.metadata.get('rosbag2', {}).get('serialized_metadata')
    if rosbag2:
        custom = yaml.safe_load(rosbag2).get('custom_data') or {}
    writer = BagWriter(bag_dir, custom_data=custom, file_name=source.name)
    definitions = {s.name: s.data.decode() for s in reader.schemas.values()}
    for topic, type_name in reader.types.items():
        meta = reader.channels[topic]
        qos = yaml.safe_load(meta.get('offered_qos_profiles') or '') or []
        writer.add_topic(topic, type_name, qos, definition=definitions.get(type_name, ''),
                         type_hash=meta.get('topic_type_hash', ''))
    for message in messages:
        writer.write(message.topic, message.data, message.log_time, message.publish_time)
    writer.close()
    return {'messages': len(messages), 'truncated': reader.truncated, 'path': str(bag_dir)}
