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


DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DOCS += sorted((ROOT / "docs/experiments").glob("*.md"))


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


GAUSS_NEWTON = "approximate_newton, actor-critic, Gauss-Newton"


@pytest.mark.parametrize(
    ("name", "runs", "reference", "holm", "budget"),
    [("gymnasium_actor_critic", 40, "approximate_newton, actor-critic", "environments", 100_000),
     ("gymnasium_gauss_newton", 15, GAUSS_NEWTON, "methods", 100_000),
     ("gymnasium_trpo", 30, GAUSS_NEWTON, "methods", 100_000),
     ("gymnasium_walltime", 4, GAUSS_NEWTON, "methods", 100_000),
     ("gymnasium_orthogonal", 20, GAUSS_NEWTON, "methods", 100_000),
     ("gymnasium_trpo10", 40, GAUSS_NEWTON, "methods", 100_000),
     ("gymnasium_hopper_seed0", 5, GAUSS_NEWTON, "methods", 1_000_000),
     ("gymnasium_hopper_batches", 4, GAUSS_NEWTON, "methods", 1_000_000),
     ("gymnasium_hopper_episodes", 12, f"{GAUSS_NEWTON}, episodes continue", "methods",
      1_000_000),
     ("gymnasium_hopper_trpo", 18, GAUSS_NEWTON, "methods", 1_000_000)],
)  # fmt: skip
def test_an_actor_critic_report_regenerates_from_its_committed_rows(
    name, runs, reference, holm, budget
):
    """The report's tables and verdicts from the per-run rows in docs/results/data/ alone (the
    learning curves need the runs)."""
    from pgn.experiments import compare

    rows = _compare_rows(name)
    assert len(rows) == runs
    text = compare.report(rows, budget, reference, holm)
    assert (RESULTS / f"{name}.md").read_text().endswith(text)


def _compare_rows(name: str):
    import json

    data = RESULTS / "data" / f"{name}.jsonl"
    return [json.loads(line) for line in data.read_text().splitlines()]


# the pre-registered comparisons' reports, each with its plan and its count of runs: make
# compare's, the first run at max_kl 0.01 it superseded, and Pendulum-v1 at 300,000 steps
COMPARE_REPORTS = {
    "gymnasium": ("gymnasium.yaml", 200),
    "gymnasium_kl0.01": ("gymnasium.yaml", 200),
    "gymnasium_pendulum_300k": ("pendulum_300k.yaml", 30),
}


def _plan(name: str):
    from pgn.experiments import aggregate

    return aggregate.load_plan(ROOT / "docs/preregistration" / COMPARE_REPORTS[name][0])


@pytest.mark.parametrize("name", COMPARE_REPORTS)
def test_a_pre_registered_report_regenerates_from_its_committed_rows(name):
    """docs/results/<name>.md's per-method and paired tables from its per-run rows (every
    environment, method and seed of its plan), the pre-registered targets, their attainability
    and the wall-time tables too (the rliable aggregates, bootstrapped, in the slow test below)."""
    from pgn.experiments import aggregate, compare

    rows, plan = _compare_rows(name), _plan(name)
    assert len(rows) == COMPARE_REPORTS[name][1]
    assert len(rows) == len(plan["environments"]) * len(plan["methods"]) * len(plan["seeds"])
    doc = (RESULTS / f"{name}.md").read_text()
    assert compare.report(rows, plan["budget"], plan["reference"]) in doc
    tables = (aggregate.targets_table, aggregate.attainability_table, aggregate.wall_table)
    for table in (make(rows, plan) for make in tables):
        assert "\n".join(table) in doc


@pytest.mark.slow
@pytest.mark.parametrize("name", COMPARE_REPORTS)
def test_a_pre_registered_reports_aggregates_regenerate_byte_for_byte(name, tmp_path):
    from pgn.experiments import aggregate, compare

    rows, plan = _compare_rows(name), _plan(name)
    text = compare.report(rows, plan["budget"], plan["reference"])
    tail = aggregate.report(rows, plan, tmp_path / f"{name}-profiles.png")
    assert (RESULTS / f"{name}.md").read_text().endswith(text + "\n" + tail)


def test_the_hopper_block_regenerates_with_its_pre_registered_test():
    """docs/results/gymnasium-1000k.md (make compare SCALE=full's Hopper-v5 block) from its
    per-run rows: compare's tables, then docs/preregistration/hopper_full.yaml's paired t family
    (compare.planned)."""
    from pgn.experiments import compare, paired_family

    rows = _compare_rows("gymnasium-1000k")
    plan = paired_family.load_plan(ROOT / "docs" / "preregistration" / "hopper_full.yaml")
    methods = {r["method"] for r in rows}
    assert {plan["reference"], *plan["pairs"]} <= methods <= set(plan["methods"])
    assert len(rows) == len(methods) * len(plan["seeds"])
    text = compare.report(rows, plan["budget"], plan["reference"])
    loaded = compare.load_plan(ROOT / "docs" / "preregistration" / "hopper_full.yaml")
    planned, figures = compare.planned(loaded, rows, RESULTS / "unused.png")
    assert figures == [] and planned == paired_family.report(rows, plan)
    assert (RESULTS / "gymnasium-1000k.md").read_text().endswith(text + "\n" + planned)


def test_the_hopper_blocks_figures_in_claims_follow_from_its_rows():
    """docs/claims.md's figures for docs/preregistration/hopper_full.yaml: the primary paired t
    intervals (both straddle 0) and the pooled secondary over seeds 0-4 and 20-25 (below 0),
    recomputed from the committed rows of both reports."""
    from pgn.experiments.paired import paired_t

    claims = " ".join((ROOT / "docs" / "claims.md").read_text().split())  # lines unwrapped
    final = {(r["method"], r["seed"]): r["return"]
             for name in ("gymnasium-1000k", "gymnasium_hopper_trpo")
             for r in _compare_rows(name)}  # fmt: skip
    for other in ("TRPO", "natural, actor-critic"):
        t = paired_t([final[(GAUSS_NEWTON, s)] - final[(other, s)] for s in range(5)])
        assert t.low < 0 < t.high
        assert f"{t.mean:.1f} [{t.low:.1f}, {t.high:+.1f}] (t p {t.p:.3g}" in claims
    pooled = [*range(5), *range(20, 26)]
    t = paired_t([final[(GAUSS_NEWTON, s)] - final[("TRPO", s)] for s in pooled])
    assert t.high < 0
    assert f"**{t.mean:.1f} [{t.low:.1f}, {t.high:.1f}]** (t p {t.p:.2g}" in claims


def _same_batch():
    import json

    from pgn.experiments import same_batch

    data = RESULTS / "data" / "gymnasium_hopper_same_batch.jsonl"
    records = [json.loads(line) for line in data.read_text().splitlines()]
    plan = same_batch.load_plan(ROOT / "docs" / "preregistration" / "hopper_same_batch.yaml")
    return records, plan


def test_the_same_batch_report_regenerates_from_its_records():
    """docs/results/gymnasium_hopper_same_batch.md from its 10 records (5 seeds x 2 paths) and
    docs/preregistration/hopper_same_batch.yaml."""
    from pgn.experiments import same_batch

    records, plan = _same_batch()
    assert sorted((r["path"], r["seed"]) for r in records) == sorted(
        (path, seed) for path in plan["paths"] for seed in plan["seeds"]
    )
    text = (RESULTS / "gymnasium_hopper_same_batch.md").read_text()
    assert text.endswith(same_batch.report(records, plan))


def test_the_same_batch_figures_in_claims_follow_from_its_records():
    """docs/claims.md's geometric-mean R with its interval, the p and the range of the mean
    cosines, recomputed from the records."""
    import math

    from pgn.experiments import same_batch
    from pgn.experiments.paired import paired_t

    records, _ = _same_batch()
    claims = " ".join((ROOT / "docs" / "claims.md").read_text().split())  # lines unwrapped
    found = [same_batch.ratios(r) for r in records]
    t = paired_t([math.log(f["R"]) for f in found])
    assert (f"{math.exp(t.mean):.3f} [{math.exp(t.low):.3f}, {math.exp(t.high):.3f}] "
            f"(t p {t.p:.3g}") in claims  # fmt: skip
    cosines = [f["cosine"] for f in found]
    assert f"{min(cosines):.4f}-{max(cosines):.4f}" in claims


def test_the_max_kl_choice_regenerates_from_its_committed_rows():
    """docs/results/gymnasium_max_kl.md's table and choice from its 72 per-run rows."""
    import json

    from pgn.experiments import max_kl

    data = RESULTS / "data" / "gymnasium_max_kl.jsonl"
    rows = [json.loads(line) for line in data.read_text().splitlines()]
    assert len(rows) == 72
    assert (RESULTS / "gymnasium_max_kl.md").read_text().endswith(max_kl.report(rows))
    assert max_kl.choose(rows)[0] == 0.03


def test_the_claims_report_regenerates_byte_for_byte_from_its_records(tmp_path):
    """docs/results/claims.md from the committed records (docs/results/data/small/), the
    pre-registration and the Tetris confirmation's scores alone: no run is read."""
    from pgn.experiments import claims

    text = claims.report(RESULTS / "data" / "small", tmp_path / "claims.md")
    assert text == (RESULTS / "claims.md").read_text()


NUMBER = re.compile(r"(?<![\w./])-?\d+(?:,\d{3})*(?:\.\d+)?(?:e-?\d+)?(?![\w/]|\.\d)")


def numbers(text: str) -> set[str]:
    """The numbers written in text, not those inside names (CartPole-v1, tabular_S10, 2.13.0)."""
    return {m.group() for m in NUMBER.finditer(text)}


def test_every_number_in_the_readme_results_comes_from_a_generated_file():
    """A number the README's Results state appears in a report some code wrote (docs/results)."""
    readme = (ROOT / "README.md").read_text()
    results = readme.split("## Results", 1)[1].split("\n## ", 1)[0]
    generated = " ".join(p.read_text() for p in RESULTS.rglob("*.md"))
    missing = sorted(n for n in numbers(results) if n not in numbers(generated))
    assert not missing, f"README Results numbers found in no generated report: {missing}"


def test_the_number_pattern_skips_names_and_versions():
    text = "CartPole-v1 tabular_S10 torch 2.13.0 ratio 1.02 [0.852, 1.22], 9-14 at 1e-9"
    assert numbers(text) == {"1.02", "0.852", "1.22", "9", "14", "1e-9"}


def test_every_reports_tables_regenerate_from_its_committed_records():
    """Each report of make reproduce (after its title) from docs/results/data/small/ alone: the
    figures need the runs, the tables do not."""
    from pgn.experiments import arm, nonlinear, run_data, tabular, tetris

    data = RESULTS / "data" / "small"
    read = lambda name: run_data.read(data / f"{name}.csv")  # noqa: E731
    texts = {
        "tabular": tabular.table(read("tabular")),
        "tetris": tetris.table(read("tetris")),
        "arm": arm.text(read("arm"), read("arm_tuning")),
        "nonlinear": nonlinear.table(read("nonlinear")),
    }
    for name, text in texts.items():
        assert (RESULTS / f"{name}.md").read_text().split("\n\n", 1)[1] == text, name


def test_the_hopper_episodes_verdict_follows_from_its_rows():
    """docs/preregistration/hopper_episodes.yaml's primary test, the paired t interval of
    continue - restart, recomputed from the committed rows: it straddles 0 (inconclusive), as
    docs/claims.md says, with the figures it gives."""
    from pgn.experiments.paired import paired_t

    rows = _compare_rows("gymnasium_hopper_episodes")
    final = {(r["method"], r["seed"]): r["return"] for r in rows}
    seeds = range(20, 26)
    d = [final[(f"{GAUSS_NEWTON}, episodes continue", s)] - final[(GAUSS_NEWTON, s)] for s in seeds]
    t = paired_t(d)
    assert t.low < 0 < t.high
    claim = f"{t.mean:.1f} [{t.low:+.1f}, {t.high:+.1f}] (paired t, p {t.p:.3f}"
    assert claim in (ROOT / "docs" / "claims.md").read_text()
