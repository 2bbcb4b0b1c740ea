"""Compact per-run tables: what a report reads from a sweep, one row per run, written as CSV so
that the runs can be left out of the repository and the report rebuilt from the table alone.

    write(path, records)   records: [{column: value}], the columns those of the first record
    read(path)             the records back, each value of the type it was written with

A value is written so that reading gives it back exactly: a float by repr (shortest round-trip),
an int by str, a bool as true/false, None as an empty cell. Each column's type is named in the
header as `name:type` (str, int, float, bool), so reading needs no schema.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

_TYPES = {str: "str", bool: "bool", int: "int", float: "float"}
_PARSE = {
    "str": str,
    "int": int,
    "float": float,
    "bool": {"true": True, "false": False}.__getitem__,
}


def _kind(column: str, records: list[dict]) -> str:
    kinds = {_TYPES.get(type(r[column])) for r in records if r[column] is not None}
    kinds = {"float"} if kinds == {"int", "float"} else kinds
    if len(kinds) > 1 or None in kinds:
        found = sorted(str(type(r[column]).__name__) for r in records)
        raise ValueError(f"run_data: column {column!r} mixes types {sorted(set(found))}")
    return kinds.pop() if kinds else "str"


def _cell(value, kind: str) -> str:
    if value is None:
        return ""
    if kind == "bool":
        return "true" if value else "false"
    return repr(float(value)) if kind == "float" else str(value)


def dumps(records: list[dict]) -> str:
    """The CSV text of records (one column per key of the first record, all records alike)."""
    if not records:
        raise ValueError("run_data: no records to write")
    columns = list(records[0])
    for r in records:
        if list(r) != columns:
            raise ValueError(f"run_data: a record's keys {list(r)} differ from {columns}")
    kinds = {c: _kind(c, records) for c in columns}
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(f"{c}:{kinds[c]}" for c in columns)
    for r in records:
        writer.writerow(_cell(r[c], kinds[c]) for c in columns)
    return out.getvalue()


def write(path: Path, records: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps(records))


def read(path: Path) -> list[dict]:
    """The records of a table that `write` made."""
    return read_text(Path(path).read_text(), str(path))


def read_text(text: str, path: str = "<text>") -> list[dict]:
    """The records of CSV text that `dumps` made; `path` names it in errors."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"run_data: {path} is empty")
    header = [cell.rsplit(":", 1) for cell in rows[0]]
    for name_kind in header:
        if len(name_kind) != 2 or name_kind[1] not in _PARSE:
            raise ValueError(f"run_data: {path}: column {':'.join(name_kind)!r} has no known type")
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(
                f"run_data: {path}: line {number} has {len(row)} cells, not {len(header)}"
            )
    return [
        {name: (_PARSE[kind](cell) if cell != "" else None)
         for (name, kind), cell in zip(header, row, strict=True)}
        for row in rows[1:]
    ]  # fmt: skip
