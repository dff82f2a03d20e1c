"""Compiled (numba) right-hand sides and integrators on plain arrays."""
