"""Generated tables included in the hand-written docs, never copied by hand.

A block of a doc

    <!-- include ../results/tabular.md table 1 -->

    | ... |

    <!-- end include -->

holds the first markdown table of docs/results/tabular.md (the path is the doc's own relative
link). `refresh` rewrites every block from its file (`make reproduce` does, after publishing its
reports), and `stale` names the blocks that differ from their file (tests/test_results_tables.py
holds every doc to it), so a doc cannot show a table its report no longer writes.

    python -m pgn.experiments.includes docs/experiments/*.md [--check]
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

BLOCK = re.compile(
    r"(<!-- include (?P<path>\S+) table (?P<n>\d+) -->\n)(?P<body>.*?)(<!-- end include -->)",
    re.S,
)


def tables(text: str) -> list[str]:
    """The markdown tables of `text` (runs of lines starting with '|'), each with its newline."""
    found, current = [], []
    for line in text.splitlines(keepends=True):
        if line.startswith("|"):
            current.append(line)
        elif current:
            found.append("".join(current))
            current = []
    if current:
        found.append("".join(current))
    return found


def _table(doc: Path, path: str, n: int) -> str:
    """The block's body: table n of the file at `path` (relative to the doc), set apart by blank
    lines (an HTML comment next to a table's row could be read as one)."""
    source = doc.parent / path
    if not source.exists():
        raise ValueError(f"{doc}: includes {path}, which does not exist")
    found = tables(source.read_text())
    if not 1 <= n <= len(found):
        raise ValueError(f"{doc}: includes table {n} of {path}, which has {len(found)}")
    return f"\n{found[n - 1]}\n"


def included(doc: Path) -> str:
    """The doc's text with every include block holding its file's table now."""

    def fill(match: re.Match) -> str:
        table = _table(doc, match["path"], int(match["n"]))
        return f"{match.group(1)}{table}{match.group(5)}"

    return BLOCK.sub(fill, doc.read_text())


def stale(doc: Path) -> list[str]:
    """The include blocks of `doc` whose table differs from its file's, as 'doc: path table n'."""
    out = []
    for match in BLOCK.finditer(doc.read_text()):
        if match["body"] != _table(doc, match["path"], int(match["n"])):
            out.append(f"{doc}: {match['path']} table {match['n']}")
    return out


def refresh(docs: list[Path]) -> list[Path]:
    """Rewrite each doc's include blocks from their files; returns the docs that changed."""
    changed = []
    for doc in docs:
        text = included(doc)
        if text != doc.read_text():
            doc.write_text(text)
            changed.append(doc)
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("docs", type=Path, nargs="+")
    parser.add_argument("--check", action="store_true", help="report stale blocks, change none")
    args = parser.parse_args(argv)
    if args.check:
        found = [line for doc in args.docs for line in stale(doc)]
        print("\n".join(found) or "includes: every block holds its file's table")
        return 1 if found else 0
    for doc in refresh(args.docs):
        print(f"includes: refreshed {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
