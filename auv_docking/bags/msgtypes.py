"""Message classes by rosbag2 type name, and the typestore for (de)serialisation."""

import importlib

from rosbags.typesys import get_typestore, Stores

_TYPESTORE = None


def typestore():
    """Return the rosbags typestore of ROS 2 Jazzy (created once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def message_class(type_name: str):
    """Return the rclpy message class of 'pkg/msg/Name' (ValueError if unknown)."""
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise ValueError(f'not a message type name: {type_name!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {type_name!r} (package not installed?)') \
            from None
