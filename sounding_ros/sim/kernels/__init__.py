"""Compiled (numba) right-hand sides and integrators on plain arrays."""

from __future__ import annotations

import numpy as np

__all__ = ["read_only_table"]


def read_only_table(a) -> np.ndarray:
    """``a`` as the one array type the kernels are compiled for: C order, float64, not
    writable (a read-only view when ``a`` is writable; ``a`` itself when it already is
    one). numba types an array argument by its dtype, layout and writability, and an
    argument of another type compiles every kernel it reaches again: about a minute,
    measured, for a vehicle whose Mach grid came out writable where the paper rocket's
    was read-only. Every table a kernel reads goes through this; the vectors a kernel
    writes, or that a caller sets per flight (the parameter vector), stay writable."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a
