"""Full message definitions and type hashes for MCAP schemas and ``metadata.yaml``.

rosbag2 stores each topic's ``.msg`` text with every dependency appended (``MSG: pkg/Type``
after a line of ``=``), and metadata version 9 the RIHS01 type hash: both from the installed
interface files where they exist (a ROS install or the PyPI wheels), else from rosbags'
Jazzy type store, so that ``ros2 bag``, Foxglove and rosbags decode what we write.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
from pathlib import Path
import re
import sys

from rosbags.typesys import Stores, get_typestore

from grasp_bags.records import normalise_type

_DELIMITER = '=' * 80 + '\n'
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


def _share_directories() -> list[Path]:
    """Where installed interfaces keep their .msg files: the ament prefixes, then the
    Python environment (the PyPI wheels of ROS install them under ``sys.prefix/share``)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def _interface_file(msgtype: str, suffix: str) -> Path | None:
    parts = normalise_type(msgtype).split('/')
    if len(parts) != 3:
        return None
    for share in _share_directories():
        candidate = share / parts[0] / parts[1] / f'{parts[2]}{suffix}'
        if candidate.is_file():
            return candidate
    return None


def _local_definition(msgtype: str) -> str | None:
    """The full text rosbag2 stores: the .msg file, then each dependency after a delimiter
    ``MSG: pkg/Type`` (recursively, each once), from the installed .msg files."""
    seen: set[str] = set()

    def text_of(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(name)
        path = _interface_file(name, '.msg')
        if path is None:
            raise FileNotFoundError(name)
        text = path.read_text()
        package = name.split('/')[0]
        dependencies = set()
        for match in _FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVES:
                continue
            dependencies.add(field_type if '/' in field_type else f'{package}/{field_type}')
        for dependency in sorted(dependencies):
            if dependency not in seen:
                seen.add(dependency)
                text += '\n' + _DELIMITER + f'MSG: {dependency}\n' + text_of(dependency,
                                                                               depth - 1)
        return text

    try:
        return text_of(msgtype, 50)
    except (OSError, RecursionError, UnicodeDecodeError):
        return None


@functools.lru_cache(maxsize=1)
def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


@functools.lru_cache(maxsize=256)
def message_definition(msgtype: str) -> tuple[str, str]:
    """(schema encoding, text) for an MCAP schema: ``ros2msg`` and the full definition from
    the installed .msg files, else from rosbags' Jazzy type store, else ('', '')."""
    msgtype = normalise_type(msgtype)
    text = _local_definition(msgtype)
    if text is not None:
        return 'ros2msg', text
    with contextlib.suppress(Exception):
        return 'ros2msg', _typestore().generate_msgdef(msgtype, ros_version=2)[0]
    return '', ''


@functools.lru_cache(maxsize=256)
def type_hash(msgtype: str) -> str:
    """RIHS01 type hash (``type_description_hash`` of metadata v9), '' when unknown."""
    msgtype = normalise_type(msgtype)
    path = _interface_file(msgtype, '.json')
    if path is not None:
        with contextlib.suppress(OSError, ValueError, KeyError, IndexError, TypeError):
            hashes = json.loads(path.read_text())['type_hashes']
            return next(h['hash_string'] for h in hashes if h['type_name'] == msgtype)
    with contextlib.suppress(Exception):
        return _typestore().hash_rihs01(msgtype)
    return ''
