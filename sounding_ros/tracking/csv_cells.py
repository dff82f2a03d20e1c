"""What the tracking files' CSV readers share (``tracking/fixes.py``, the GNSS fixes,
and ``tracking/radar_fixes.py``, a radar station's track): the rows of a file without
its comments, the header checked against the columns, a cell as a number, the error
naming the file, line, field and value, and the optional sigmas of a row."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from sounding_ros.errors import InputDataError

__all__ = ["FixDrop", "cell_error", "number", "csv_rows", "checked_header", "sigmas"]


@dataclass(frozen=True)
class FixDrop:
    """A row, or a value of a row, dropped: where and why."""

    line: int
    field: str
    what: str            # "row" or "value"
    reason: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.field}: {self.what} dropped ({self.reason})"


def cell_error(path: Path, line: int, field: str, value: str,
               reason: str) -> InputDataError:
    """The error of one cell: ``FILE: line N: FIELD = 'VALUE': REASON``."""
    return InputDataError(f"{path}: line {line}: {field} = {value!r}: {reason}")


def number(path: Path, line: int, field: str, text: str) -> float:
    """The cell as a float: NaN for 'nan' or empty; an error for anything else."""
    t = text.strip()
    if t == "" or t.lower() == "nan":
        return math.nan
    try:
        v = float(t)
    except ValueError:
        raise cell_error(path, line, field, text, "not a number") from None
    if math.isinf(v):
        raise cell_error(path, line, field, text, "not a finite number")
    return v


def csv_rows(path: str | Path, what: str) -> tuple[Path, list[tuple[int, list[str]]]]:
    """The file's non-empty rows that are not ``#`` comments, with their line numbers
    (``what`` names the file in the error when it cannot be read)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputDataError(f"{p}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputDataError(f"{p}: cannot be read as a text CSV ({exc})") from None
    return p, [(i, cells) for i, cells in enumerate(csv.reader(text.splitlines()), start=1)
               if cells and any(c.strip() for c in cells)
               and not cells[0].lstrip().startswith("#")]


def checked_header(path: Path, rows: list[tuple[int, list[str]]],
                   required: tuple[str, ...], optional: tuple[str, ...]) -> list[str]:
    """The header's column names: every required one, nothing unknown, none twice."""
    if not rows:
        raise InputDataError(f"{path}: no header row: the file is empty (columns "
                             f"{', '.join(required)} are needed)")
    line, names = rows[0]
    names = [n.strip() for n in names]
    unknown = [n for n in names if n not in required + optional]
    if unknown:
        raise InputDataError(f"{path}: line {line}: unknown column(s) {unknown}: the "
                             f"columns are {list(required)} and optionally {list(optional)}")
    missing = [n for n in required if n not in names]
    if missing:
        raise InputDataError(f"{path}: line {line}: the required column(s) {missing} are "
                             f"missing (header {names})")
    if len(set(names)) != len(names):
        raise InputDataError(f"{path}: line {line}: a column named twice in {names}")
    return names


def sigmas(path: Path, line: int, values: dict[str, float], names: tuple[str, ...],
           drops: list[FixDrop], fallback: str) -> dict[str, float]:
    """A row's optional sigmas (NaN where not given): an empty or NaN cell dropped and
    said (``fallback`` names what stands in), a sigma not positive an error."""
    out = {}
    for n in names:
        s = values.get(n, math.nan)
        if n in values and math.isnan(s):
            drops.append(FixDrop(line, n, "value", f"NaN or empty: {fallback} is used"))
        elif not math.isnan(s) and not s > 0.0:
            raise cell_error(path, line, n, repr(s), "a standard deviation must be positive")
        out[n] = s
    return out
