"""Every name in docs/api.md's table resolves: the top-level names from `pgn` itself, dotted ones
from their module, and a method or option after a class from that class."""

import importlib
import inspect
import re
from pathlib import Path

import pgn

API = Path(__file__).resolve().parent.parent / "docs" / "api.md"


def _resolve(name: str, containers: list):
    """(value, its container if a module or class): pgn.a.b from its module; X or X.y from the
    latest of the cell's modules and classes that has X, else from pgn."""
    parts = name.split("(")[0].rstrip(".").lstrip(".").split(".")
    if parts[0] == "pgn" and len(parts) > 1:
        for cut in range(len(parts), 0, -1):
            try:
                owner = importlib.import_module(".".join(parts[:cut]))
                break
            except ModuleNotFoundError:
                continue
        parts = parts[cut:]
    else:
        owner = next((c for c in reversed(containers) if hasattr(c, parts[0])), pgn)
    value = owner
    for part in parts:
        owner, value = value, getattr(value, part)
    keep = value if inspect.ismodule(value) or inspect.isclass(value) else owner
    return value, keep


def test_every_name_in_the_api_table_resolves():
    rows = [line for line in API.read_text().splitlines() if line.startswith("| `")]
    assert len(rows) > 20
    unresolved = []
    for row in rows:
        containers = [pgn]
        for name in re.findall(r"`([^`]+)`", row.split(" | ")[0]):
            if " " in name or "=" in name:  # a command line, not a name
                continue
            try:
                containers.append(_resolve(name, containers)[1])
            except AttributeError:
                unresolved.append(name)
    assert unresolved == []
    assert {"gauss_newton", "diagonal_gauss_newton", "KLRadius"} <= set(pgn.__all__)
