"""The training loop: estimate -> direction -> step -> update -> log -> checkpoint.

The only module with side effects. One run is one optimiser on one repetition (a row of the seed
matrices); Hydra multirun sweeps optimisers and repetitions. Iteration k (1-based) estimates with
seed direction[rep, k-1] and searches steps with seed step_search[rep, k-1], so every optimiser
sees the same random numbers, and a resumed run repeats an uninterrupted one bit for bit.

Run directory: provenance.json, config.yaml, checkpoint.pt (atomic, every iteration; only what a
resume needs, so its size does not grow with the run), history.jsonl (one line per iteration,
appended after the checkpoint; on resume cut back to, or completed from, the checkpoint),
summary.json, tb/.
"""

from __future__ import annotations

import fcntl
import json
import math
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from pgn import directions
from pgn.checkpoint import load_checkpoint, save_checkpoint
from pgn.config import ConfigError, RunError, validate
from pgn.directions.held import held_fixed
from pgn.provenance import as_markdown, provenance
from pgn.seeds import SeedPlan
from pgn.steps import Fixed, InverseSqrt, LinearAnneal, LineSearch, StepSet
from pgn.tasks import build_task

_RUN_ONLY_KEYS = ("resume", "progress")  # left out of a run's identity
# may differ between a run and its resumption: they change no number (Tetris games are seeded per
# game, so the numba thread count changes no outcome, tested); `iterations` may grow, except under
# a schedule that depends on it
_HARMLESS = ("tensorboard", "threads", "env.threads")
_NOT_SCALARS = ("iteration", "seed/direction", "seed/step", "params", "step/reason", "stopped")
# a deterministic search that stopped for one of these with alpha = 0 would repeat itself exactly
_STALLED = ("no_progress", "best_found", "not_ascent", "not_finite_start")


def make_direction(optimiser):
    """(stats, params, held) -> Direction; held: indices of parameters kept fixed, or None."""
    function = getattr(directions, optimiser.name)
    if optimiser.name == "em":
        base = function
    elif optimiser.name == "steepest":
        base = lambda stats, params: function(stats)  # noqa: E731
    else:
        base = lambda stats, params: function(stats, optimiser.floor)  # noqa: E731

    def choose(stats, params, held):
        if held is None:
            return base(stats, params)
        return held_fixed(base, stats, params, held, restrict=optimiser.name != "em")

    return choose


def make_step(step, iterations: int):
    return {
        "fixed": lambda: Fixed(step.alpha),
        "inverse_sqrt": lambda: InverseSqrt(step.alpha),
        "linear_anneal": lambda: LinearAnneal(step.alpha, iterations),
        "step_set": lambda: StepSet(tuple(step.candidates)),
        "line_search": lambda: LineSearch(
            step.method,
            step.initialisation,
            step.initial,
            step.c1,
            step.c2,
            step.first_trial_max,
            step.max_step,
            step.max_evaluations,
        ),
    }[step.name]()


def _identity(cfg: DictConfig) -> str:
    plain = OmegaConf.to_container(cfg, resolve=True)
    for key in _RUN_ONLY_KEYS:
        plain.pop(key, None)
    return json.dumps(plain, sort_keys=True)


def _flat(tree: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _check_resumable(saved: str, cfg: DictConfig, done: int, run_dir: Path) -> None:
    """Refuse to resume a checkpoint under a config that would change its numbers, naming every
    key that differs; harmless keys may differ, and `iterations` may grow past `done`."""
    before, now = _flat(json.loads(saved)), _flat(json.loads(_identity(cfg)))
    keys = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
    extensible = cfg.step.name != "linear_anneal"  # its schedule is a function of iterations
    changed = [k for k in keys if k not in _HARMLESS and not (k == "iterations" and extensible)]
    if changed:
        shown = ", ".join(
            f"{k} (checkpoint {before.get(k)!r}, now {now.get(k)!r})" for k in changed
        )
        raise ConfigError(
            f"config: the checkpoint in {run_dir} was written with another configuration: "
            f"{shown}; resume with the checkpoint's values (`pgn resume {run_dir}` reads them), "
            "or choose another hydra.run.dir"
        )
    if cfg.iterations < done:
        raise ConfigError(
            f"config: iterations={cfg.iterations} is below the {done} the checkpoint in "
            f"{run_dir} has already run; resume with iterations >= {done}"
        )


def _is_finite(value) -> bool:
    return not isinstance(value, float) or math.isfinite(value)


def _history(path: Path) -> list[dict]:
    """history.jsonl's rows, up to a line cut short by a kill (which can only be the last)."""
    rows = []
    for line in path.read_text().splitlines() if path.exists() else []:
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return rows


def _restore_history(path: Path, state: dict) -> None:
    """Cut history.jsonl back to the checkpoint's iteration (a killed run may have appended a
    line, or half a line, after its checkpoint), or complete it with the checkpoint's last row
    (killed between the checkpoint and its line). Rewritten atomically."""
    rows = [r for r in _history(path) if r["iteration"] <= state["iteration"]]
    if not rows or rows[-1]["iteration"] < state["iteration"]:
        rows.append(state["last_row"])
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("".join(json.dumps(r) + "\n" for r in rows))
    temporary.replace(path)


def _same(a: torch.Tensor | None, b: torch.Tensor | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and torch.equal(a, b))


def _hparams(cfg: DictConfig, env) -> dict:
    flat = {
        "optimiser": cfg.optimiser.name,
        "step": cfg.step.name,
        "repetition": cfg.seeds.repetition,
        "master_seed": cfg.seeds.master,
        "iterations": cfg.iterations,
    }
    flat.update({f"env.{k}": v for k, v in vars(env).items() if isinstance(v, int | float | str)})
    return flat


class _Log:
    """TensorBoard: every history row's scalars against iteration, and the objective again
    against samples (for estimators that draw them), with the hparams and provenance, in one
    event file and no sub-runs. The event file is a view of history.jsonl: a resumed run rewrites
    it from the history (repaired to the checkpoint), so no point is lost or repeated."""

    def __init__(self, run_dir: Path, enabled: bool, hparams: dict):
        self.writer, self.hparams, self.samples = None, hparams, 0
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            for old in (run_dir / "tb").glob("events.out.tfevents.*"):
                old.unlink()
            self.writer = SummaryWriter(str(run_dir / "tb"))

    def row(self, row: dict) -> None:
        """One history row: the estimate describes w_k-1, where it was made (logged at k - 1 and
        the samples before it); everything else describes w_k."""
        if self.writer is None:
            return
        k, samples, before = row["iteration"], row["samples/total"], self.samples
        for tag, value in row.items():
            if value is None or tag in _NOT_SCALARS or tag == "samples/total" and k > 0:
                continue
            at = (k - 1, before) if tag.startswith("objective/estimate") else (k, samples)
            self.writer.add_scalar(tag, float(value), at[0])
            if tag.startswith("objective/") and at[1] > 0:
                self.writer.add_scalar(f"by_samples/{tag}", float(value), at[1])
        self.writer.add_scalar("samples/total", float(samples), k)
        self.samples = samples

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def _hparams(self):
        from torch.utils.tensorboard.summary import hparams

        return hparams(self.hparams, {"final/objective": 0.0})

    def header(self, record: dict) -> None:
        if self.writer is None:
            return
        self.writer.add_text("provenance", as_markdown(record), 0)
        self.writer.add_text("config", "```\n" + json.dumps(record["config"], indent=1) + "\n```")
        experiment, start, _ = self._hparams()
        self.writer.file_writer.add_summary(experiment)
        self.writer.file_writer.add_summary(start)

    def close(self, final: dict | None, iteration: int) -> None:
        if self.writer is None:
            return
        if final is not None:
            self.writer.add_scalar("final/objective", final["objective"], iteration)
            for key, value in final["evaluation"].items():
                self.writer.add_scalar(f"final/{key}", value, iteration)
            self.writer.file_writer.add_summary(self._hparams()[2])
        self.writer.close()


def _record(stats, direction, step, exact_value, times, samples) -> dict:
    diagnostics = {
        f"direction/{k}": float(v)
        for k, v in direction.diagnostics.items()
        if isinstance(v, int | float | bool)
    }
    return {
        "objective/estimate": stats.objective.item(),
        "objective/estimate_stderr": stats.stderr.objective.item() if stats.stderr else None,
        "objective/exact": exact_value,
        "objective/after_step": step.objective,
        "step/size": step.size,
        "step/evaluations": step.evaluations,
        "step/reason": step.reason,
        **{f"step/{k}": float(v) for k, v in step.info.items()},
        "direction/norm": direction.vector.norm().item(),
        "direction/slope": direction.slope,
        "gradient/norm": stats.gradient.norm().item(),
        **diagnostics,
        **{f"estimator/{k}": float(v) for k, v in stats.info.items()},
        **{f"time/{k}": v for k, v in times.items()},
        "samples/total": samples,
    }


def train(cfg: DictConfig, run_dir: Path) -> dict:
    """Run (or resume) one training run in `run_dir`; returns the summary."""
    env = validate(cfg)
    torch.set_num_threads(cfg.threads)
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = _hold(run_dir)
    try:
        return _train(cfg, env, run_dir)
    finally:
        lock.close()


def _hold(run_dir: Path):
    """An exclusive lock on run_dir/.lock for this process's lifetime (flock: the kernel drops
    it when the process dies, so a killed run leaves no stale lock)."""
    handle = open(run_dir / ".lock", "a")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise ConfigError(
            f"config: another live pgn run holds {run_dir} (its lock file {run_dir / '.lock'}); "
            "wait for it to finish, or choose another hydra.run.dir"
        ) from None
    return handle


def _train(cfg: DictConfig, env, run_dir: Path) -> dict:
    checkpoint_path = run_dir / "checkpoint.pt"
    identity = _identity(cfg)
    if checkpoint_path.exists() and not cfg.resume:
        raise ConfigError(
            f"config: resume=False but {run_dir} already holds a checkpoint; pass resume=true to "
            "continue it, or choose another hydra.run.dir"
        )
    plan = SeedPlan(cfg.seeds.master, cfg.seeds.n_experiments, cfg.iterations)
    rep = cfg.seeds.repetition
    direction_seeds, step_seeds = plan.matrix("direction")[rep], plan.matrix("step_search")[rep]
    task = build_task(
        env,
        plan.per_experiment("problem")[rep],
        plan.per_experiment("init")[rep],
        needs_hessian=cfg.optimiser.name == "newton",
    )
    choose_direction = make_direction(cfg.optimiser)
    step_rule = make_step(cfg.step, cfg.iterations)

    resumed = checkpoint_path.exists()
    if resumed:
        state = load_checkpoint(checkpoint_path)
        _check_resumable(state["identity"], cfg, state["iteration"], run_dir)
        state["identity"] = identity  # an extended run resumes from its new length
    summary_path = run_dir / "summary.json"
    finished = resumed and (state["iteration"] >= cfg.iterations or state.get("stopped"))
    if finished and summary_path.exists():  # nothing to run, nothing to log again
        return json.loads(summary_path.read_text())
    history_path = run_dir / "history.jsonl"
    if resumed:
        _restore_history(history_path, state)
    else:
        first_row = {
            "iteration": 0,
            "objective/exact": task.exact(task.initial) if task.exact else None,
            "samples/total": 0,
            "params": task.initial.tolist(),
        }
        state = {
            "identity": identity,
            "iteration": 0,
            "params": task.initial.clone(),
            "previous_step": None,  # {"size", "start"} of the last step taken
            "samples": 0,
            "seconds": 0.0,  # the iterations' time so far
            "stopped": None,  # {"iteration", "reason"} once a deterministic run cannot move
            "last_row": first_row,  # history.jsonl's line for `iteration`
        }
        history_path.write_text(json.dumps(first_row) + "\n")
    record = provenance(OmegaConf.to_container(cfg, resolve=True))
    if not resumed:
        (run_dir / "provenance.json").write_text(json.dumps(record, indent=1))
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    log = _Log(run_dir, cfg.tensorboard, _hparams(cfg, env))
    log.header(json.loads((run_dir / "provenance.json").read_text()) if resumed else record)
    for logged in _history(history_path):
        log.row(logged)
    log.flush()

    params = state["params"]
    bar = tqdm(
        range(state["iteration"] + 1, cfg.iterations + 1),
        initial=state["iteration"],
        total=cfg.iterations,
        desc=f"{cfg.optimiser.name} rep {rep}",
        disable=not cfg.progress,
        leave=False,
    )
    final = None
    try:
        for k in bar:
            if state.get("stopped"):
                break
            started = time.perf_counter()
            stats = task.estimate(params, int(direction_seeds[k - 1]))
            estimated = time.perf_counter()
            held = task.frozen(k) if task.frozen else None
            direction = choose_direction(stats, params, held)
            directed = time.perf_counter()
            step = step_rule(
                params,
                direction,
                task.evaluate,
                iteration=k,
                previous=state["previous_step"],
                seed=int(step_seeds[k - 1]),
                start=stats.objective.item() if task.deterministic else None,
            )
            stepped = time.perf_counter()
            params = params + step.size * direction.vector
            before = state["samples"]
            samples = before + stats.samples + step.samples
            if task.deterministic and step.objective is not None:
                exact_value = step.objective  # U(w_k+1), evaluated bit for bit by the search
            else:
                exact_value = task.exact(params) if task.exact else None
            times = {
                "estimate": estimated - started,
                "direction": directed - estimated,
                "step": stepped - directed,
                "iteration": time.perf_counter() - started,
            }
            # a deterministic run whose search cannot move w would repeat this iteration exactly,
            # unless the held parameters change later (two_phase): then it stops here
            last_held = task.frozen(cfg.iterations) if task.frozen else None
            stalled = task.deterministic and step.size == 0 and step.reason in _STALLED
            stopped = stalled and _same(held, last_held)
            if not torch.isfinite(params).all() or not _is_finite(exact_value):
                raise RunError(
                    f"the run diverged at iteration {k}: the parameters or the objective are not "
                    f"finite after a step of {step.size:g} (step.name={cfg.step.name}); nothing "
                    f"of iteration {k} was written, and {checkpoint_path} holds iteration {k - 1}"
                )
            row = {
                "iteration": k,
                "seed/direction": int(direction_seeds[k - 1]),
                "seed/step": int(step_seeds[k - 1]),
                "params": params.tolist(),
                **_record(stats, direction, step, exact_value, times, samples),
                **({"stopped": step.reason} if stopped else {}),
            }
            row = {t: v if _is_finite(v) else None for t, v in row.items()}  # e.g. condition inf
            state.update(
                iteration=k,
                params=params,
                previous_step={"size": step.size, "start": step.info.get("start")}
                if step.size > 0
                else state["previous_step"],
                samples=samples,
                seconds=state["seconds"] + times["iteration"],
                stopped={"iteration": k, "reason": step.reason} if stopped else None,
                last_row=row,
            )
            saving = time.perf_counter()
            save_checkpoint(checkpoint_path, state)
            row = {**row, "time/checkpoint": time.perf_counter() - saving}
            with open(history_path, "a") as handle:
                handle.write(json.dumps(row, allow_nan=False) + "\n")
            log.row(row)
            log.flush()
            shown = exact_value if exact_value is not None else stats.objective.item()
            bar.set_postfix(objective=f"{shown:.4g}")
        last = state["last_row"]
        evaluated = {}
        if task.final is not None:
            evaluated = task.final(params, int(plan.per_experiment("evaluation")[rep]))
        final = {
            "iterations": state["iteration"],
            "objective": task.exact(params)
            if task.exact
            else evaluated.get("objective", last.get("objective/estimate")),
            "evaluation": evaluated,
            "params": params.tolist(),
            "samples": state["samples"],
            "seconds": state["seconds"],
            "stopped": state.get("stopped"),
        }
        summary_path.write_text(json.dumps(final, indent=1))
    finally:
        bar.close()
        log.close(final, state["iteration"])
    return final
