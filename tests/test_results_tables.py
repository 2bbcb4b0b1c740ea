"""Every Markdown table the reports wrote (docs/results) has, in every row, the header's number of
cells: a `|` inside a cell is escaped (pgn.experiments.runs.markdown_row)."""

import re
from pathlib import Path

import pytest

from pgn.experiments import includes
from pgn.experiments.runs import markdown_row

ROOT = Path(__file__).resolve().parents[1]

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


DOCS = sorted((ROOT / "docs").glob("*.md")) + sorted((ROOT / "docs/experiments").glob("*.md"))


def test_every_table_a_doc_includes_is_its_reports_table():
    """The hand-written docs show the tables the reports wrote, not a copy that went stale."""
    assert sum(d.read_text().count("<!-- include ") for d in DOCS) >= 8
    assert [line for doc in DOCS for line in includes.stale(doc)] == []


def test_a_stale_include_is_named_and_refreshed(tmp_path):
    (tmp_path / "report.md").write_text("# r\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\nend\n")
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- include report.md table 1 -->\n\n| a | b |\n|---|---|\n| 1 | 3 |\n\n"
                   "<!-- end include -->\ny\n")  # fmt: skip
    assert includes.stale(doc) == [f"{doc}: report.md table 1"]
    assert includes.refresh([doc]) == [doc]
    assert "| 1 | 2 |" in doc.read_text() and "| 1 | 3 |" not in doc.read_text()
    assert includes.stale(doc) == [] and includes.refresh([doc]) == []


@pytest.mark.parametrize(
    ("name", "runs", "reference", "holm"),
    [("gymnasium_actor_critic", 40, "approximate_newton, actor-critic", "environments"),
     ("gymnasium_gauss_newton", 15, "approximate_newton, actor-critic, Gauss-Newton", "methods"),
     ("gymnasium_trpo", 30, "approximate_newton, actor-critic, Gauss-Newton", "methods"),
     ("gymnasium_walltime", 4, "approximate_newton, actor-critic, Gauss-Newton", "methods")],
)  # fmt: skip
def test_an_actor_critic_report_regenerates_from_its_committed_rows(name, runs, reference, holm):
    """The report's tables and verdicts from the per-run rows in docs/results/data/ alone (the
    learning curves need the runs)."""
    import json

    from pgn.experiments import compare

    data = RESULTS / "data" / f"{name}.jsonl"
    rows = [json.loads(line) for line in data.read_text().splitlines()]
    assert len(rows) == runs
    text = compare.report(rows, 100_000, reference, holm)
    assert (RESULTS / f"{name}.md").read_text().endswith(text)
