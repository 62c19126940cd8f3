"""Python message classes by type name ('sensor_msgs/msg/Image'), without rosidl_runtime_py.

``rosidl_runtime_py.utilities.get_message`` does this on a ROS install, but it is not among
the PyPI wheels; the generated classes live in importable ``<pkg>.msg`` modules either way.
"""

from __future__ import annotations

import importlib


class UnknownMessageTypeError(LookupError):
    """The type's package is not installed here (or the name is malformed)."""


def message_class(msgtype: str) -> type:
    """The class of 'pkg/msg/Type' (also 'pkg/Type'), or UnknownMessageTypeError saying why."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(p.isidentifier() for p in parts) \
            or parts[1] not in ('msg', 'srv', 'action'):
        raise UnknownMessageTypeError(f'{msgtype!r} is not a message type name (pkg/msg/Type)')
    package, kind, name = parts
    try:
        module = importlib.import_module(f'{package}.{kind}')
    except ImportError as error:
        raise UnknownMessageTypeError(f'{msgtype}: package {package} is not installed '
                                 f'({error})') from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type) or not hasattr(cls, '_TYPE_SUPPORT'):
        raise UnknownMessageTypeError(f'{msgtype}: no message {name} in {package}.{kind}')
    return cls
