"""Rebuild a bag whose recorder was killed: summary, embedded metadata and metadata.yaml.

Everything in the complete chunks of the damaged file is kept (a killed recorder loses at most
its last, unfinished chunk). The damaged file is kept beside as ``<name>.mcap.damaged``; a
complete bag is left alone.
"""

from __future__ import annotations

from pathlib import Path
import shutil
from typing import Any

import yaml

from auv_domp import safe_yaml
from auv_domp.recording.reader import BagReader, resolve
from auv_domp.recording.writer import BagError, BagWriter, EARLY_CUSTOM_DATA


def recover(bag: str | Path) -> dict[str, Any]:
    """Rewrite the bag at ``bag`` (directory or .mcap) from what its file holds.

    A complete file with its ``metadata.yaml`` is left as it is; a complete file without one
    is rewritten and the original removed (nothing was lost); a cut file is rewritten from
    its complete chunks and kept as ``<name>.mcap.damaged``.

    Returns
    -------
    dict with ``messages`` (count kept), ``truncated`` (whether the file was cut),
    ``changed`` (whether anything was rewritten) and ``path`` (the bag directory).

    Raises
    ------
    BagError
        for a path that is not a bag, or a file that holds no complete chunk.
    """
    source = resolve(bag)
    bag_dir = source.parent
    reader = BagReader(source)
    messages = list(reader.messages())
    result = {'messages': len(messages), 'truncated': reader.truncated, 'changed': False,
              'path': str(bag_dir)}
    if not reader.truncated and (bag_dir / 'metadata.yaml').is_file():
        return result
    if not messages:
        raise BagError(f'{source}: holds no complete message ({source.stat().st_size} bytes): '
                       'nothing to recover')
    custom = dict(reader.metadata.get(EARLY_CUSTOM_DATA, {}))  # a cut file has only this
    rosbag2 = reader.metadata.get('rosbag2', {}).get('serialized_metadata')
    if rosbag2:
        try:
            document = safe_yaml.load(rosbag2)
        except yaml.YAMLError as err:
            raise BagError(f'{source}: the bag\'s metadata is refused ({err})') from None
        custom = (document.get('custom_data') if isinstance(document, dict) else None) or {}
    # Written beside, in a folder of its own, and put in place only once complete: a full disk
    # or a read-only folder leaves the original as it was (a second recover must not take a
    # half-written file for the bag and rename it over the original).
    scratch = bag_dir / RECOVERY_FOLDER
    shutil.rmtree(scratch, ignore_errors=True)
    try:
        _rewrite(reader, messages, scratch, source, custom)
        kept = _free_name(source.with_name(
            source.name + ('.damaged' if reader.truncated else '.original')))
        source.rename(kept)
        (bag_dir / 'metadata.yaml').unlink(missing_ok=True)
        (scratch / source.name).rename(source)
        (scratch / 'metadata.yaml').rename(bag_dir / 'metadata.yaml')
    except BagError:
        raise
    except OSError as err:
        raise BagError(f'{bag_dir}: cannot rewrite the bag there ({err.strerror or err}); '
                       'the original is unchanged') from None
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    if not reader.truncated:
        kept.unlink()
    return {**result, 'changed': True}


def _qos(text: str, source: Path, topic: str) -> list:
    """A channel's recorded QoS profiles (a list; [] when there are none)."""
    try:
        profiles = safe_yaml.load(text)
    except yaml.YAMLError as err:
        raise BagError(f'{source}: the QoS of {topic} is refused ({err})') from None
    return profiles if isinstance(profiles, list) else []


RECOVERY_FOLDER = '.recovering'
"""Folder inside the bag directory where the rewritten bag is built."""


def _rewrite(reader: BagReader, messages: list, folder: Path, source: Path,
             custom: dict[str, str]) -> None:
    """Write the messages of ``reader`` as a complete bag in ``folder``.

    Raises
    ------
    BagError
        when the bag cannot be written completely (disk full, read-only); nothing of it is
        kept.
    """
    writer = BagWriter(folder, custom_data=custom, file_name=source.name)
    definitions = {s.name: s.data.decode() for s in reader.schemas.values()}
    try:
        for topic, type_name in reader.types.items():
            meta = reader.channels[topic]
            qos = _qos(meta.get('offered_qos_profiles') or '', source, topic)
            writer.add_topic(topic, type_name, qos, definition=definitions.get(type_name, ''),
                             type_hash=meta.get('topic_type_hash', ''))
        for message in messages:
            writer.write(message.topic, message.data, message.log_time, message.publish_time)
    except BagError:
        pass  # writer.failed says why
    finally:
        writer.close()
    if writer.failed is not None:
        why = writer.failed.split(';')[0].split(': ', 1)[-1]
        raise BagError(f'{source}: the bag could not be rewritten ({why}); the original is '
                       'unchanged: make room and run auv-domp recover again')


def _free_name(path: Path) -> Path:
    """``path``, or ``path.1``, ``path.2`` ... when it is taken (an earlier recovery's)."""
    candidate, k = path, 0
    while candidate.exists():
        k += 1
        candidate = path.with_name(f'{path.name}.{k}')
    return candidate
