"""Decoding of recorded messages (MCAP, CDR) without ROS, with the ``rosbags`` type store.

The deserialised objects have the attribute shape of the rclpy messages, so the extractors of
`ride_comfort_node.messages.registry` read them exactly as they read live messages.
`decode_columns` reads chosen fields of many messages at once (numpy on the byte offsets the
message definition gives each row), for the messages it can read exactly as `deserialize`.
"""

from __future__ import annotations

import functools

import numpy as np
from rosbags.typesys import Stores, get_typestore

__all__ = ["decode_columns", "deserialize", "typestore"]


@functools.cache
def typestore():
    """The rosbags ROS 2 Jazzy type store (built once per process: it is immutable)."""
    return get_typestore(Stores.ROS2_JAZZY)


def deserialize(data: bytes, msgtype: str):
    """A rosbags message object from CDR bytes of type ``pkg/msg/Type``."""
    return typestore().deserialize_cdr(data, msgtype)


# --------------------------------------------------------------------------- batch decoding

class _Unsupported(Exception):
    """A layout the column decoder does not handle (sequences, arrays of messages/strings)."""


_PRIMITIVES = {"bool": "u1", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1",
               "int16": "i2", "uint16": "u2", "int32": "i4", "uint32": "u4", "int64": "i8",
               "uint64": "u8", "float32": "f4", "float64": "f8"}


class _Walk:
    """Byte offsets of every row's fields, walked over the message definition for all rows at
    once (little-endian CDR: each primitive aligned to its size from the payload start,
    strings a uint32 length including the terminating NUL)."""

    def __init__(self, buf: np.ndarray, base: np.ndarray, size: np.ndarray, wanted: set[str]):
        self.buf, self.base, self.size, self.wanted = buf, base, size, wanted
        self.pos = np.zeros(base.size, dtype=np.int64)  # from the payload start (base)
        self.ok = np.ones(base.size, dtype=bool)
        self.found: dict[str, tuple[np.ndarray, str]] = {}

    def _fits(self, nbytes) -> None:
        self.ok &= self.pos + nbytes <= self.size

    def _align(self, a: int) -> None:
        self.pos = (self.pos + a - 1) & -a

    def read(self, dtype: str) -> np.ndarray:
        """The value of type ``dtype`` at each row's position (0 where the row is not ok)."""
        n = np.dtype(dtype).itemsize
        at = np.where(self.ok, self.base + self.pos, 0)
        cols = self.buf[at[:, None] + np.arange(n)] if self.buf.size >= n else \
            np.zeros((at.size, n), np.uint8)
        return np.ascontiguousarray(cols).view("<" + dtype)[:, 0]

    def message(self, msgtype: str, prefix: str = "") -> None:
        for name, desc in typestore().get_msgdef(msgtype).fields:
            path = prefix + name
            kind = desc[0].name
            if kind == "NAME":
                self.message(desc[1], path + ".")
            elif kind == "BASE" and desc[1][0] == "string":
                self._string()
            elif kind == "BASE":
                self._primitive(path, _PRIMITIVES[desc[1][0]])
            elif kind == "ARRAY" and desc[1][0][0].name == "BASE" and desc[1][0][1][0] != "string":
                dt = _PRIMITIVES[desc[1][0][1][0]]
                n = np.dtype(dt).itemsize
                self._align(n)
                self._fits(n * desc[1][1])
                for i in range(desc[1][1]):
                    if f"{path}[{i}]" in self.wanted:
                        self.found[f"{path}[{i}]"] = (self.pos + i * n, dt)
                self.pos = self.pos + n * desc[1][1]
            else:
                raise _Unsupported(f"{path}: {kind}")

    def _primitive(self, path: str, dt: str) -> None:
        n = np.dtype(dt).itemsize
        self._align(n)
        self._fits(n)
        if path in self.wanted:
            self.found[path] = (self.pos.copy(), dt)
        self.pos = self.pos + n

    def _string(self) -> None:
        self._align(4)
        self._fits(4)
        length = self.read("u4").astype(np.int64)
        self.ok &= length >= 1
        end = self.pos + 4 + length  # after the terminator
        self.ok &= end <= self.size
        last = np.where(self.ok, self.base + end - 1, 0)
        self.ok &= self.buf[last] == 0 if self.buf.size else False
        first = np.where(self.ok, self.base + self.pos + 4, 0)
        if self.buf.size:  # a string with a non-ASCII byte is left to rosbags (UTF-8 rules)
            bounds = np.empty(2 * first.size, dtype=np.int64)
            bounds[0::2], bounds[1::2] = first, last  # max over [first, last), or the NUL
            self.ok &= np.maximum.reduceat(self.buf, bounds)[0::2] < 0x80
        self.pos = np.where(self.ok, end, self.pos)


def decode_columns(datas: list[bytes], msgtype: str, fields: tuple[str, ...]):
    """Fields of many CDR messages of one type at once (numpy on fixed offsets).

    ``fields`` are dotted paths to primitive fields (``"header.stamp.sec"``,
    ``"orientation_covariance[0]"``). Returns ``(ok, columns)``: ``ok`` (K,) marks the messages
    decoded here, which are exactly those that `deserialize` reads and that are little-endian
    with ASCII strings; ``columns`` maps each path to its (K,) values (meaningless where not
    ok). The other messages (big-endian, non-ASCII or damaged strings, short or overlong
    data) are left to `deserialize`, which reads them or raises as before. Raises ValueError
    when the type has a layout the column decoder does not handle (sequences).
    """
    size = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
    buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
    start = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.int64) if size.size else size
    head = np.where(size >= 4, start, 0)
    ok = (size >= 4) & (buf[head] == 0) & (buf[np.minimum(head + 1, max(buf.size - 1, 0))] == 1) \
        if buf.size else np.zeros(size.size, dtype=bool)
    walk = _Walk(buf, start + 4, size - 4, set(fields))
    walk.ok &= ok
    try:
        walk.message(msgtype)
    except _Unsupported as exc:
        raise ValueError(f"{msgtype}: no column decoding for {exc}") from None
    # rosbags refuses more than 3 bytes after the last field (padding)
    walk.ok &= walk.pos + 3 >= walk.size
    cols = {}
    for path in fields:
        if path not in walk.found:
            raise ValueError(f"{msgtype} has no primitive field {path!r}")
        walk.pos, dt = walk.found[path]
        cols[path] = walk.read(dt)
    return walk.ok, cols
