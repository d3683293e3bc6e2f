"""Decoding of recorded messages (MCAP, CDR) without ROS, with the ``rosbags`` type store.

The deserialised objects have the attribute shape of the rclpy messages, so the extractors of
`ride_comfort_node.messages.registry` read them exactly as they read live messages.
"""

from __future__ import annotations

import functools

from rosbags.typesys import Stores, get_typestore

__all__ = ["deserialize", "typestore"]


@functools.cache
def typestore():
    """The rosbags ROS 2 Jazzy type store (built once per process: it is immutable)."""
    return get_typestore(Stores.ROS2_JAZZY)


def deserialize(data: bytes, msgtype: str):
    """A rosbags message object from CDR bytes of type ``pkg/msg/Type``."""
    return typestore().deserialize_cdr(data, msgtype)
