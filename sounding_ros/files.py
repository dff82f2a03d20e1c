"""Output files that are whole or absent: written beside their place, then renamed.

A write that fails half-way (a full disk, a lost mount, an interrupt) leaves no truncated
file behind, and the OSError it raises names the file the user asked for (a failed
``write()`` alone carries no file name)."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_output", "write_text_atomic"]


@contextmanager
def atomic_output(path: str | Path, mode: str = "w", **open_kw) -> Iterator[IO]:
    """``open(path, mode)`` for writing, through ``.<name>.part`` and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part")
    try:
        with open(tmp, mode, **open_kw) as fh:
            yield fh
        os.replace(tmp, path)
    except OSError as exc:
        _discard(tmp)
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    except BaseException:
        _discard(tmp)
        raise


def write_text_atomic(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    with atomic_output(path, "w", encoding=encoding) as fh:
        fh.write(text)


def _discard(tmp: Path) -> None:
    try:
        tmp.unlink(missing_ok=True)
    except OSError:
        pass
