"""Every Markdown table the reports wrote (docs/results) has, in every row, the header's number of
cells: a `|` inside a cell is escaped (pgn.experiments.runs.markdown_row)."""

import re
from pathlib import Path

import pytest

from pgn.experiments.runs import markdown_row

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"
UNESCAPED = re.compile(r"(?<!\\)\|")


def cells(line: str) -> int:
    return len(UNESCAPED.findall(line)) - 1


def tables(text: str):
    """Each table's rows (header first), as runs of lines that start with '|'."""
    block = []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
        elif block:
            yield block
            block = []


@pytest.mark.parametrize("path", sorted(RESULTS.rglob("*.md")), ids=lambda p: p.name)
def test_every_row_has_the_headers_cells(path):
    for block in tables(path.read_text()):
        width = cells(block[0])
        assert all(cells(row) == width for row in block), (path, block[0])


def test_a_bar_inside_a_cell_is_escaped():
    row = markdown_row(["||(-H2)/c - G||", "3"])
    assert cells(row) == 2 and row.startswith("| \\|\\|(-H2)/c")
