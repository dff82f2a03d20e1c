"""Content hashes of immutable values: the keys of every cache in the project.

``fingerprint(value)`` is a SHA-256 over the value's content: dataclass fields (by name,
recursively), numpy arrays (dtype, shape and bytes), numbers (``repr``, so 1.0 and 1 differ
only where the types differ), strings, enums, tuples, lists and mappings. Two values with
the same content have the same fingerprint wherever and whenever they were built, and a
change anywhere inside gives a new one: a cache keyed on it can never hand back a result
computed for another vehicle or environment.

A dataclass field declared with ``metadata={"fingerprint": False}`` is left out (the file
a rocket was read from names it but does not change its flight); a class with a
``fingerprint_content()`` method is hashed by what that returns (a wind profile by its
layers, not by the text of its provenance).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
from collections.abc import Mapping

import numpy as np

__all__ = ["fingerprint"]


def _feed(h, value) -> None:
    if value is None:
        h.update(b"N")
    elif isinstance(value, bool):
        h.update(b"T" if value else b"F")
    elif isinstance(value, enum.Enum):
        h.update(b"E" + type(value).__name__.encode() + b":" + repr(value.value).encode())
    elif isinstance(value, (int, float, np.floating, np.integer)):
        h.update(b"n" + repr(float(value) if isinstance(value, np.floating)
                             else value).encode())
    elif isinstance(value, str):
        b = value.encode()
        h.update(b"s%d:" % len(b) + b)
    elif isinstance(value, bytes):
        h.update(b"b%d:" % len(value) + value)
    elif isinstance(value, np.ndarray):
        arr = np.ascontiguousarray(value)
        h.update(b"a" + arr.dtype.str.encode() + repr(arr.shape).encode())
        h.update(arr.tobytes())
    elif hasattr(value, "fingerprint_content") and not isinstance(value, type):
        h.update(b"C" + type(value).__qualname__.encode())
        _feed(h, value.fingerprint_content())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(b"D" + type(value).__qualname__.encode() + b"{")
        for f in dataclasses.fields(value):
            if f.metadata.get("fingerprint", True):
                h.update(f.name.encode() + b"=")
                _feed(h, getattr(value, f.name))
        h.update(b"}")
    elif isinstance(value, (tuple, list)):
        h.update(b"(%d:" % len(value))
        for v in value:
            _feed(h, v)
        h.update(b")")
    elif isinstance(value, Mapping):
        h.update(b"{%d:" % len(value))
        for k in sorted(value, key=repr):
            _feed(h, k)
            _feed(h, value[k])
        h.update(b"}")
    else:
        raise TypeError(f"cannot fingerprint a {type(value).__name__}: give it a "
                        "fingerprint_content() method or make it a dataclass")


def fingerprint(value) -> str:
    """The SHA-256 hex digest of ``value``'s content (see the module docstring)."""
    h = hashlib.sha256()
    _feed(h, value)
    return h.hexdigest()
