"""Approximate Newton against natural gradient on the same batches (issue 23): a comparison's
pgn runs replayed, each with the other direction as a shadow (pgn.trainer.shadow), so that at
every iteration both directions come from one estimate and are sized by one trust region, and
what each step buys is measured on that batch.

    python -m pgn.experiments.same_batch --runs runs/compare-full/Hopper-v5 --seeds 0 1 2 3 4
        [--jobs 2] [--out runs/same_batch] [--publish docs/results]
        [--plan docs/preregistration/hopper_same_batch.yaml]

1. Replays: for each seed, the approximate Newton run (RUNS/<its directory>/<seed>/config.yaml)
   with the natural gradient run's optimiser as its shadow, and the natural gradient run with
   approximate Newton's. A replay must walk its original's path bit for bit (every iteration's
   parameters equal to its history's); the study stops, naming the run and the iteration, if
   one does not. A replay resumes from its checkpoint; a finished one is not run again.
2. Per replay r and iteration k: g_AN(k), g_nat(k), the exact surrogate gains L(w') - L(w) on
   the batch of the two trust-region steps (0 for a zero step), their first-order gains
   beta grad U . q, and the K-metric cosine between the directions; kept as sums over BINS
   bins of iterations (records/<path>-<seed>.json, and DIR/data/NAME.jsonl with --publish).
3. Report: R_r = sum_k g_AN(k) / sum_k g_nat(k) per replay, the plan's one-sample t on log R_r
   (pgn.experiments.paired.paired_t; verdict_mean's rule), the descriptive secondaries, and a
   figure of R along the runs.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from pgn.experiments.compare import directory_name
from pgn.experiments.paired import paired_t, verdict_mean
from pgn.experiments.runs import copy_out
from pgn.experiments.wall_clock import WallClock

APPROXIMATE_NEWTON = "approximate_newton, actor-critic, Gauss-Newton"
NATURAL = "natural, actor-critic"
# each path's method -> (the shadow's name in its rows, the method whose optimiser it shadows)
SHADOWS = {
    APPROXIMATE_NEWTON: ("natural", NATURAL),
    NATURAL: ("approximate_newton", APPROXIMATE_NEWTON),
}
BINS = 10
MEASURES = ("g_an", "g_nat", "linear_an", "linear_nat", "cosine", "an_larger")


def replay(runs: Path, method: str, seed: int, out: Path) -> dict:
    """Replay RUNS/<method>/<seed> with its shadow into OUT/<method>/<seed> (resumed if begun),
    check that it walked the original's path, and return its record (binned())."""
    from pgn.trainer.loop import train
    from pgn.trainer.saved import saved_config

    name, other = SHADOWS[method]
    original = runs / directory_name(method) / str(seed)
    cfg = saved_config(original)
    shadowed = OmegaConf.to_container(saved_config(runs / directory_name(other) / str(seed)))
    cfg.shadow = {name: shadowed["optimiser"]}
    cfg.resume = True
    target = out / directory_name(method) / str(seed)
    begun = time.perf_counter()
    train(cfg, target)
    seconds = time.perf_counter() - begun
    rows = [json.loads(line) for line in (target / "history.jsonl").read_text().splitlines()]
    walked = [json.loads(line) for line in (original / "history.jsonl").read_text().splitlines()]
    differs = first_difference(walked, rows)
    if differs is not None:
        raise SystemExit(
            f"same_batch: the replay of {original} left its path at iteration {differs} "
            f"({target}); the study is void"
        )
    return {"path": method, "seed": seed, "iterations": len(rows) - 1, "seconds": seconds,
            "bins": binned(measures(rows[1:], method))}  # fmt: skip


def first_difference(original: list[dict], replayed: list[dict]) -> int | None:
    """The first iteration whose parameters differ between two histories (or whose row one of
    them lacks), else None."""
    for k in range(max(len(original), len(replayed))):
        if k >= len(original) or k >= len(replayed):
            return k
        if original[k]["params"] != replayed[k]["params"]:
            return k
    return None


def measures(rows: list[dict], method: str) -> dict[str, np.ndarray]:
    """Per iteration (rows of a replay of `method`, iteration 1 on): g_an, g_nat (exact
    surrogate gains of the two steps, 0 for a zero step), linear_an, linear_nat (their
    first-order gains beta grad U . q), cosine (the directions' K-metric cosine) and an_larger
    (1 where g_an > g_nat, else 0)."""
    name, _ = SHADOWS[method]
    key = f"shadow/{name}/"
    own = np.array([r["step/surrogate_gain"] if r["step/size"] > 0 else 0.0 for r in rows])
    shadow = np.array([r[key + "surrogate_gain"] if r[key + "size"] > 0 else 0.0 for r in rows])
    own_linear = np.array([r["step/size"] * r["direction/slope"] for r in rows])
    shadow_linear = np.array([r[key + "gain_linear"] for r in rows])
    cosine = np.array([r[key + "metric_cosine"] for r in rows])
    ours = method == APPROXIMATE_NEWTON
    g_an, g_nat = (own, shadow) if ours else (shadow, own)
    return {
        "g_an": g_an,
        "g_nat": g_nat,
        "linear_an": own_linear if ours else shadow_linear,
        "linear_nat": shadow_linear if ours else own_linear,
        "cosine": cosine,
        "an_larger": (g_an > g_nat).astype(float),
    }


def binned(values: dict[str, np.ndarray]) -> list[dict]:
    """The per-iteration measures as sums over BINS consecutive bins of iterations (as equal
    as np.array_split makes them), each with its count."""
    n = len(values["cosine"])
    edges = [len(part) for part in np.array_split(np.arange(n), BINS)]
    out, start = [], 0
    for count in edges:
        out.append({"count": count, **{m: float(values[m][start:start + count].sum())
                                       for m in MEASURES}})  # fmt: skip
        start += count
    return out


def totals(record: dict) -> dict[str, float]:
    """A record's sums over all its iterations, and its count."""
    return {m: sum(b[m] for b in record["bins"]) for m in ("count", *MEASURES)}


def ratios(record: dict) -> dict[str, float]:
    """R (exact gains), R_linear (first-order gains), the mean cosine and the share of
    iterations where approximate Newton's exact gain is the larger, of a record."""
    t = totals(record)
    return {
        "R": _ratio(t["g_an"], t["g_nat"]),
        "R_linear": _ratio(t["linear_an"], t["linear_nat"]),
        "cosine": _ratio(t["cosine"], t["count"]),
        "an_larger": _ratio(t["an_larger"], t["count"]),
    }


def _ratio(a: float, b: float) -> float:
    """a / b, nan where b is 0 (an empty bin, or a run whose steps gained nothing)."""
    return a / b if b != 0 else math.nan


def load_plan(path: Path) -> dict:
    """The pre-registration, with "file" its file name (the report names it)."""
    return OmegaConf.to_container(OmegaConf.load(path)) | {"file": Path(path).name}


def report(records: list[dict], plan: dict) -> str:
    """The replays' table and the plan's primary test, as markdown."""
    records = sorted(records, key=lambda r: (r["path"] != APPROXIMATE_NEWTON, r["seed"]))
    found = [ratios(r) for r in records]
    test = paired_t([math.log(f["R"]) for f in found])
    verdict = verdict_mean(test.mean, test.p, plan["alpha"])
    words = {"supported": "approximate Newton buys more per step",
             "not supported": "approximate Newton buys less per step",
             "inconclusive": "inconclusive"}  # fmt: skip
    lines = [
        f"## Pre-registered test (docs/preregistration/{plan['file']})", "",
        f"{plan['environment']}, {len(records)} replays (seeds {', '.join(map(str, plan['seeds']))}"
        " on each path). R = sum g_AN / sum g_nat, the exact surrogate gains of the two "
        "trust-region steps on each iteration's batch; one-sample t on log R, two-sided.", "",
        "| mean log R [95% t] | geometric-mean R [95%] | t p | verdict |", "|---|---|---|---|",
        f"| {test.mean:+.4f} [{test.low:+.4f}, {test.high:+.4f}] | {math.exp(test.mean):.3f} "
        f"[{math.exp(test.low):.3f}, {math.exp(test.high):.3f}] | {test.p:.3g} | "
        f"{words[verdict]} |", "",
        "Per replay (descriptive beside R: R_linear, the same ratio of first-order gains "
        "beta grad U . q; the mean K-metric cosine between the two directions; the share of "
        "iterations where approximate Newton's exact gain is the larger):", "",
        "| path | seed | iterations | R | R_linear | mean cosine | AN larger | replay seconds |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for record, f in zip(records, found, strict=True):
        lines.append(f"| {record['path']} | {record['seed']} | {record['iterations']} | "
                     f"{f['R']:.4f} | {f['R_linear']:.4f} | {f['cosine']:.4f} | "
                     f"{f['an_larger']:.3f} | {record['seconds']:,.0f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def figure(records: list[dict], path: Path) -> None:
    """R along the runs: each replay's ratio of exact gains per bin, by path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    colours = {APPROXIMATE_NEWTON: "tab:blue", NATURAL: "tab:orange"}
    for record in records:
        x = np.arange(1, len(record["bins"]) + 1)
        y = [_ratio(b["g_an"], b["g_nat"]) for b in record["bins"]]
        label = f"on {record['path']}'s paths" if record["seed"] == 0 else None
        ax.plot(x, y, "o-", ms=3, lw=1, color=colours[record["path"]], label=label)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set_xlabel(f"tenth of the run (iterations, {BINS} bins)")
    ax.set_ylabel("R = sum g_AN / sum g_nat")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(runs: Path, seeds, out: Path, jobs: int, kept=lambda: None) -> list[dict]:
    """Every replay (both paths, each seed), `jobs` at a time; records/ keeps each as it comes
    (then kept() is called) and a replay with a record is not run again. Runs the originals
    lack (a history or a config) are named before any replay starts."""
    records = out / "records"
    wanted = [(method, seed) for seed in seeds for method in SHADOWS]
    file = lambda method, seed: records / f"{directory_name(method)}-{seed}.json"  # noqa: E731
    pending = [key for key in wanted if not file(*key).exists()]
    lacking = [str(runs / directory_name(method) / str(seed)) for method, seed in pending
               if not all((runs / directory_name(method) / str(seed) / name).is_file()
                          for name in ("config.yaml", "history.jsonl"))]  # fmt: skip
    if lacking:
        raise SystemExit(f"same_batch: no finished run to replay in {', '.join(lacking)}")
    records.mkdir(parents=True, exist_ok=True)
    context = multiprocessing.get_context("spawn")  # not forked: torch's threads
    with ProcessPoolExecutor(jobs, mp_context=context) as pool:
        futures = {pool.submit(replay, runs, method, seed, out): (method, seed)
                   for method, seed in pending}  # fmt: skip
        for future in as_completed(futures):
            file(*futures[future]).write_text(json.dumps(future.result()))
            kept()
    return [json.loads(file(*key).read_text()) for key in wanted]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, required=True, help="a comparison's environment "
                        "directory, e.g. runs/compare-full/Hopper-v5")  # fmt: skip
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/same_batch"))
    parser.add_argument("--publish", type=Path, help="copy the report, figure and records here")
    parser.add_argument("--plan", type=Path, required=True, help="the pre-registration")
    parser.add_argument("--name", default="gymnasium_hopper_same_batch")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        raise SystemExit(f"same_batch: --jobs must be >= 1, got {args.jobs}")
    plan = load_plan(args.plan)
    clock = WallClock(args.out / "wall_seconds.json")
    try:
        records = run(args.runs, args.seeds, args.out, args.jobs, kept=clock.write)
    finally:  # a failed or interrupted invocation keeps the time it spent
        wall = clock.write()
    data = args.out / "data" / f"{args.name}.jsonl"
    data.parent.mkdir(exist_ok=True)
    data.write_text("".join(json.dumps(r) + "\n" for r in records))
    figure(records, args.out / f"{args.name}.png")
    text = (f"# Approximate Newton against natural gradient on the same batches\n\n"
            f"Replays of {args.runs}'s runs: {wall / 60:,.0f} minutes of wall time on this "
            f"machine, summed over the invocations that ran them, {args.jobs} at a time; "
            f"figure: [{args.name}.png]({args.name}.png).\n\n"
            + report(records, plan))  # fmt: skip
    (args.out / f"{args.name}.md").write_text(text)
    copy_out([args.out / f"{args.name}.md", args.out / f"{args.name}.png"], args.publish)
    copy_out([data], args.publish and args.publish / "data")
    print(text)


if __name__ == "__main__":
    main()
