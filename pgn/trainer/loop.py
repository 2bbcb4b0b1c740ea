"""The training loop: estimate -> direction -> step -> update -> log -> checkpoint.

The only module with side effects. One run is one optimiser on one repetition (a row of the seed
matrices); Hydra multirun sweeps optimisers and repetitions. Iteration k (1-based) estimates with
seed direction[rep, k-1] and searches steps with seed step_search[rep, k-1], so every optimiser
sees the same random numbers, and a resumed run repeats an uninterrupted one bit for bit.

Lanes (seeds.lanes > 1): one process runs repetitions repetition .. repetition + lanes - 1 side by
side, each in its own directory RUN_DIR/seeds.repetition=K with the config it would have alone
(seeds.lanes = 1), so `pgn resume` works on a lane and every lane equals its run alone, bit for
bit (tested). Their statistics and line-search trials are evaluated together (pgn.tasks.batch:
the arm's instances in one compiled pass); a lane's time is its share of the batch's (the
estimate split evenly, the search by evaluations). A lane that stops waits for the rest.

Run directory: provenance.json, config.yaml, checkpoint.pt (atomic, every iteration; only what a
resume needs, so its size does not grow with the run), history.jsonl (one line per iteration,
appended after the checkpoint; on resume cut back to, or completed from, the checkpoint),
summary.json, tb/.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from pgn.core.linalg import NonFiniteCurvature
from pgn.core.seeds import SeedPlan
from pgn.directions import registry as directions
from pgn.directions.agreement import agreement
from pgn.steps import LineSearch
from pgn.steps import registry as step_rules
from pgn.tasks import build_batch, build_task
from pgn.tasks.batch import Batch
from pgn.tasks.task import Task, TaskContext
from pgn.trainer import shadow, stopping
from pgn.trainer.callbacks import Callback, TensorBoard, hparams
from pgn.trainer.checkpoint import load_checkpoint, save_checkpoint
from pgn.trainer.config import ConfigError, RunError, typed, validate
from pgn.trainer.interrupt import Interrupt
from pgn.trainer.provenance import provenance, with_resumption
from pgn.trainer.row import COMPACT, is_finite, record
from pgn.trainer.run_dir import check_resumable, history_rows, hold, identity, restore_history


def train(cfg: DictConfig, run_dir: Path, callbacks: Sequence[Callback] = ()) -> dict | list[dict]:
    """Run (or resume) one training run in `run_dir`, or with seeds.lanes > 1 one per lane in
    run_dir/seeds.repetition=K; returns the summary (a list of them for lanes). `callbacks`
    (pgn.trainer.callbacks.Callback) see every lane's start, rows and end, after TensorBoard's."""
    env, run_dir = validate(cfg), Path(run_dir)
    torch.set_num_threads(cfg.threads)
    lanes = _lanes(cfg, run_dir)
    if cfg.seeds.lanes > 1:  # `pgn resume RUN_DIR` reads it
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    locks = []
    try:
        for _, lane_dir in lanes:
            lane_dir.mkdir(parents=True, exist_ok=True)
            locks.append(hold(lane_dir))
        summaries = _train(cfg, env, lanes, callbacks)
    finally:
        for lock in locks:
            lock.close()
    return summaries[0] if cfg.seeds.lanes == 1 else summaries


def _lanes(cfg: DictConfig, run_dir: Path) -> list[tuple[DictConfig, Path]]:
    """(config, directory) of each lane: the run itself, or each repetition of seeds.lanes with
    the config it would have alone."""
    if cfg.seeds.lanes == 1:
        return [(cfg, run_dir)]
    lanes = []
    for rep in range(cfg.seeds.repetition, cfg.seeds.repetition + cfg.seeds.lanes):
        lane = cfg.copy()
        lane.seeds.repetition, lane.seeds.lanes = rep, 1
        lanes.append((lane, run_dir / f"seeds.repetition={rep}"))
    return lanes


@dataclass(frozen=True)
class _Run:
    """What one run's configuration fixes: its task, seeds, rules and files."""

    cfg: DictConfig
    env: object
    run_dir: Path
    task: Task
    direction_seeds: np.ndarray  # (iterations,)
    step_seeds: np.ndarray  # (iterations,)
    evaluation_seed: int
    choose_direction: Callable
    step_rule: Callable
    # plain copies of the keys read every iteration (a DictConfig lookup costs ~30 us)
    iterations: int
    history_kind: str
    checkpoint_every: int
    shadows: dict  # name -> (stats, params, held) -> Direction (pgn.trainer.shadow)

    @property
    def checkpoint(self) -> Path:
        return self.run_dir / "checkpoint.pt"

    @property
    def history(self) -> Path:
        return self.run_dir / "history.jsonl"

    @property
    def summary(self) -> Path:
        return self.run_dir / "summary.json"


def _bind(lanes: list[tuple[DictConfig, Path]], env) -> tuple[list[_Run], Batch]:
    """Each lane's _Run, and the Batch that estimates and evaluates them together."""
    cfg = lanes[0][0]
    plan = SeedPlan(cfg.seeds.master, cfg.seeds.n_experiments, cfg.iterations)
    # what the direction reads, and what the step rule reads (kl_radius: the Fisher)
    needs = directions.needs(typed(cfg, "optimiser")) | step_rules.STEPS[cfg.step.name].needs
    shadows, shadows_read = shadow.build(cfg)
    needs |= shadows_read
    direction_seeds, step_seeds = plan.matrix("direction"), plan.matrix("step_search")
    problem_seeds, init_seeds = plan.per_experiment("problem"), plan.per_experiment("init")
    evaluation_seeds = plan.per_experiment("evaluation")
    runs = []
    for lane, run_dir in lanes:
        rep = lane.seeds.repetition
        context = TaskContext(
            int(problem_seeds[rep]), int(init_seeds[rep]), needs, lane.progress, lane.policy
        )
        task = build_task(env, context)
        if lane.patience is not None and not task.deterministic:
            raise ConfigError(
                f"patience={lane.patience}: only a run whose objective is computed exactly and "
                f"deterministically (env=arm) can stop on a flat objective; env={env.name}'s "
                f"is not. Use patience=null"
            )
        runs.append(
            _Run(
                lane,
                env,
                run_dir,
                task,
                direction_seeds[rep],
                step_seeds[rep],
                int(evaluation_seeds[rep]),
                directions.build(typed(lane, "optimiser")),
                step_rules.build(typed(lane, "step"), lane.iterations),
                lane.iterations,
                lane.history,
                lane.checkpoint_every,
                shadows,
            )
        )
    rule = runs[0].step_rule
    needs_slope = not isinstance(rule, LineSearch) or rule.needs_slope
    return runs, build_batch(env, [run.task for run in runs], needs, needs_slope)


def _start(run: _Run) -> tuple[dict, bool]:
    """The state to go on from, and whether it was resumed: a fresh state (history.jsonl,
    provenance.json and config.yaml written), or the checkpoint's, checked against the config and
    with history.jsonl repaired to it."""
    cfg, task = run.cfg, run.task
    resumed = run.checkpoint.exists()
    if resumed and not cfg.resume:
        raise ConfigError(
            f"config: resume=False but {run.run_dir} already holds a checkpoint; pass resume=true "
            "to continue it, or choose another hydra.run.dir"
        )
    if resumed:
        state = load_checkpoint(run.checkpoint)
        check_resumable(state["identity"], cfg, state["iteration"], run.run_dir)
        state["identity"] = identity(cfg)  # an extended run resumes from its new length
        if task.restore is not None and state.get("task") is not None:
            task.restore(state["task"])
        restore_history(run.history, state)
        written = run.run_dir / "provenance.json"
        record = with_resumption(json.loads(written.read_text()), state["iteration"])
        written.write_text(json.dumps(record, indent=1))
        return state, True
    first_row = {
        "iteration": 0,
        "objective/exact": task.exact(task.initial) if task.exact else None,
        "samples/total": 0,
        "params": task.initial.tolist(),
    }
    state = {
        "identity": identity(cfg),
        "iteration": 0,
        "params": task.initial.clone(),
        "previous_step": None,  # {"size", "start"} of the last step taken
        "samples": 0,
        "seconds": 0.0,  # the iterations' time so far
        "stopped": None,  # {"iteration", "reason"} once a deterministic run cannot move
        "last_row": first_row,  # history.jsonl's line for `iteration`
    }
    run.history.write_text(json.dumps(first_row) + "\n")
    record = provenance(OmegaConf.to_container(cfg, resolve=True))
    (run.run_dir / "provenance.json").write_text(json.dumps(record, indent=1))
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return state, False


def _iteration(runs: list[_Run], batch: Batch, lanes: list[int], states: list[dict], k: int):
    """Iteration k of the lanes `lanes` (each at k - 1; runs and states are theirs): estimate ->
    direction -> step -> update. Returns the lanes' new states, whose last_row is the history
    row; writes nothing."""
    started = time.perf_counter()
    params = torch.stack([state["params"] for state in states])  # (n, d)
    seeds = [int(run.direction_seeds[k - 1]) for run in runs]
    all_stats = batch.estimate(lanes, params, seeds)
    share = (time.perf_counter() - started) / len(runs)
    chosen, out = [], list(states)
    for j, (run, stats) in enumerate(zip(runs, all_stats, strict=True)):
        begun = time.perf_counter()
        held = run.task.frozen(k) if run.task.frozen else None
        try:
            direction = run.choose_direction(stats, params[j], held)
        except NonFiniteCurvature as error:
            if not run.task.deterministic:
                raise RunError(
                    f"iteration {k}: {error} (optimiser.name={run.cfg.optimiser.name})"
                ) from None
            # the same statistics would come back at every try: the run ends at iteration k - 1
            stopped = {"iteration": k - 1, "reason": "curvature_not_finite"}
            out[j] = {**states[j], "stopped": stopped}
            continue
        chosen.append((j, direction, held, time.perf_counter() - begun))
    steps, step_times = _steps(runs, batch, lanes, params, all_stats, chosen, states, k)
    for (j, direction, held, direction_time), step, step_time in zip(
        chosen, steps, step_times, strict=True
    ):
        times = {"estimate": share, "direction": direction_time, "step": step_time}
        run, stats = runs[j], all_stats[j]
        shadowed = {}
        if run.shadows:
            size = partial(_sized, run, params[j], stats, states[j], k)
            shadowed = shadow.row(run.shadows, stats, params[j], held, direction, size,
                                  _metric(run, stats))  # fmt: skip
        out[j] = _advance(run, states[j], stats, direction, held, step, times, k, shadowed)
    return out


def _steps(runs, batch, lanes, params, all_stats, chosen, states, k):
    """Each chosen lane's step and the seconds it took: a line search runs every lane's search in
    lockstep (one batched evaluation per round; time shared by evaluations), any other rule lane
    by lane."""
    rule, deterministic = runs[0].step_rule, runs[0].task.deterministic
    if not chosen:
        return [], []
    if not isinstance(rule, LineSearch):
        steps, times = [], []
        for j, direction, _, _ in chosen:
            begun = time.perf_counter()
            steps.append(_sized(runs[j], params[j], all_stats[j], states[j], k, direction))
            times.append(time.perf_counter() - begun)
        return steps, times
    rows = [j for j, *_ in chosen]
    seeds = [int(runs[j].step_seeds[k - 1]) for j in rows]
    begun = time.perf_counter()
    steps = rule.lockstep(
        params[rows],
        [direction for _, direction, _, _ in chosen],
        lambda at, points: batch.evaluate(
            [lanes[rows[i]] for i in at], points, [seeds[i] for i in at]
        ),
        previous=[states[j]["previous_step"] for j in rows],
        starts=[all_stats[j].objective.item() if deterministic else None for j in rows],
    )
    seconds = time.perf_counter() - begun
    used = sum(step.evaluations for step in steps) or 1
    return steps, [seconds * step.evaluations / used for step in steps]


def _metric(run: _Run, stats) -> Callable | None:
    """v -> M v, the product a rule that reads the estimate sizes its steps by (kl_radius,
    trust_region: this lane's estimate, its KL's), else None."""
    rule, name = run.step_rule, run.cfg.step.name
    if not step_rules.STEPS[name].needs:
        return None
    hint = ("use step.kl=fisher (the estimator's Fisher)" if rule.kl == "states"
            else "choose another step rule")  # fmt: skip
    return stats.operator(rule.metric, f"step={name} with step.kl={rule.kl}", hint)


def _sized(run: _Run, params, stats, state: dict, k: int, direction):
    """The step a rule that draws no line-search trials in lockstep gives `direction` at
    iteration k of this lane (the run's own direction, or a shadow's)."""
    metric = _metric(run, stats)
    return run.step_rule(
        params,
        direction,
        run.task.evaluate,
        iteration=k,
        previous=state["previous_step"],
        seed=int(run.step_seeds[k - 1]),
        start=stats.objective.item() if run.task.deterministic else None,
        **({} if metric is None else {"metric": metric, "stats": stats}),
    )


def _advance(
    run: _Run, state: dict, stats, direction, held, step, times: dict, k: int, shadowed: dict
) -> dict:
    """One lane's state after iteration k's step: the update, its checks and its history row
    (with the shadows' entries, `shadowed`)."""
    task, params = run.task, state["params"] + step.size * direction.vector
    samples = state["samples"] + stats.samples + step.samples
    if task.deterministic and step.objective is not None:
        exact_value = step.objective  # U(w_k+1), evaluated bit for bit by the search
    else:
        exact_value = task.exact(params) if task.exact else None
    if not torch.isfinite(params).all() or not is_finite(exact_value):
        raise RunError(
            f"the run diverged at iteration {k}: the parameters or the objective are not finite "
            f"after a step of {step.size:g} (step.name={run.cfg.step.name}); nothing of "
            f"iteration {k} was written, and {run.checkpoint} holds iteration {k - 1}"
        )
    times["iteration"] = times["estimate"] + times["direction"] + times["step"]
    reason, flat, anchor = stopping.stop(
        run.cfg, task, state, stats, step, exact_value, samples, held, run.iterations
    )
    agreeing = {f"agreement/{t}": v for t, v in agreement(stats).items()} if task.diagnose else {}
    row = {
        "iteration": k,
        "seed/direction": int(run.direction_seeds[k - 1]),
        "seed/step": int(run.step_seeds[k - 1]),
        "params": params.tolist(),
        **record(stats, direction, step, exact_value, times, samples),
        **agreeing,
        **shadowed,
        **({"stopped": reason} if reason else {}),
    }
    if run.history_kind == "compact":
        row = {t: v for t, v in row.items() if t in COMPACT}
    return {
        **state,
        "iteration": k,
        "params": params,
        "previous_step": {"size": step.size, "start": step.info.get("start")}
        if step.size > 0
        else state["previous_step"],
        "samples": samples,
        "seconds": state["seconds"] + times["iteration"],
        "stopped": {"iteration": k, "reason": reason} if reason else None,
        "flat": flat,  # iterations since U last rose by more than patience_tolerance
        "anchor": anchor,  # U then
        "task": copy.deepcopy(task.state()) if task.state else None,  # what the task learnt
        "last_row": {t: v if is_finite(v) else None for t, v in row.items()},  # condition inf
    }


def _finish(run: _Run, state: dict) -> dict:
    """The summary: the final policy's objective (exact where known, else evaluated on fresh
    seeds of the evaluation stream), written to summary.json."""
    task, params = run.task, state["params"]
    evaluated = task.final(params, run.evaluation_seed) if task.final is not None else {}
    if task.exact:
        objective = task.exact(params)
    else:
        objective = evaluated.get("objective", state["last_row"].get("objective/estimate"))
    summary = {
        "iterations": state["iteration"],
        "objective": objective,
        "evaluation": evaluated,
        "params": params.tolist(),
        "samples": state["samples"],
        "seconds": state["seconds"],
        "stopped": state.get("stopped"),
    }
    run.summary.write_text(json.dumps(summary, indent=1))
    return summary


def _ended(state: dict, iterations: int) -> bool:
    """Has the run taken its last iteration, or stopped early?"""
    return state["iteration"] >= iterations or bool(state.get("stopped"))


def _train(cfg: DictConfig, env, lanes: list[tuple[DictConfig, Path]], callbacks) -> list[dict]:
    runs, batch = _bind(lanes, env)
    try:
        return _run(cfg, env, runs, batch, callbacks)
    finally:
        for run in runs:
            if run.task.close is not None:
                run.task.close()


def _started_hooks(cfg: DictConfig, env, runs: list[_Run], callbacks) -> list[list[Callback]]:
    """Each lane's callbacks, its own TensorBoard and the caller's, told the run has started."""
    hooks = []
    for run in runs:
        lane = ([TensorBoard(hparams(run.cfg, env))] if cfg.tensorboard else []) + list(callbacks)
        record = json.loads((run.run_dir / "provenance.json").read_text())
        for hook in lane:
            hook.start(run.run_dir, history_rows(run.history), record)
        hooks.append(lane)
    return hooks


def _run(cfg: DictConfig, env, runs: list[_Run], batch: Batch, callbacks) -> list[dict]:
    """The lanes' iterations from where their checkpoints left them, logged, then summarised."""
    started = [_start(run) for run in runs]
    states = [state for state, _ in started]
    finished = lambda state: _ended(state, cfg.iterations)  # noqa: E731
    done = all(resumed and finished(st) for st, resumed in started)
    if done and all(run.summary.exists() for run in runs):  # nothing to run, nothing to log again
        return [json.loads(run.summary.read_text()) for run in runs]
    hooks = _started_hooks(cfg, env, runs, callbacks)
    # lanes that stopped early stay behind; a killed job's lanes may have checkpointed at
    # different iterations: the loop starts at the earliest lane still to run
    first = min((st["iteration"] for st in states if not finished(st)), default=cfg.iterations)
    reps = [run.cfg.seeds.repetition for run in runs]
    bar = tqdm(
        range(first + 1, cfg.iterations + 1),
        initial=first,
        total=cfg.iterations,
        desc=f"{cfg.optimiser.name} rep {reps[0]}" + (f"-{reps[-1]}" if len(reps) > 1 else ""),
        disable=not cfg.progress or not sys.stderr.isatty(),  # no carriage returns in a pipe
    )
    summaries = None
    with Interrupt() as interrupt:
        try:
            for k in bar:
                if all(finished(state) for state in states):
                    break
                due = [
                    i
                    for i, state in enumerate(states)
                    if state["iteration"] == k - 1 and not finished(state)
                ]
                if not due:  # every lane still to run is ahead of k (resumed at a later checkpoint)
                    continue
                new = _iteration([runs[i] for i in due], batch, due, [states[i] for i in due], k)
                for i, state in zip(due, new, strict=True):
                    states[i] = state
                    _write(runs[i], hooks[i], state, k)
                if len(runs) == 1 and states[0]["iteration"] == k:
                    row = states[0]["last_row"]
                    shown = row.get("objective/exact")
                    shown = shown if shown is not None else row["objective/estimate"]
                    bar.set_postfix(objective=f"{shown:.4g}")
                if interrupt.asked is not None:  # checkpoint_every > 1: write them now
                    for run, state in zip(runs, states, strict=True):
                        save_checkpoint(run.checkpoint, state)
                interrupt.check()
            bar.set_postfix_str("final evaluation", refresh=True)
            summaries = [_finish(run, state) for run, state in zip(runs, states, strict=True)]
        finally:
            bar.close()
            for i, (run, lane) in enumerate(zip(runs, hooks, strict=True)):
                for hook in lane:
                    hook.end(
                        run.run_dir, summaries[i] if summaries else None, states[i]["iteration"]
                    )
    return summaries


def _write(run: _Run, hooks: list[Callback], state: dict, k: int) -> None:
    """After iteration k of one lane: its checkpoint (every checkpoint_every iterations, and when
    the run ends), then its history row and TensorBoard scalars (none if it stopped before k)."""
    saving = time.perf_counter()
    if _ended(state, run.iterations) or k % run.checkpoint_every == 0:
        save_checkpoint(run.checkpoint, state)
    if state["iteration"] < k:  # stopped before iteration k could be taken: no row
        return
    row = dict(state["last_row"])
    if run.history_kind == "full":
        row["time/checkpoint"] = time.perf_counter() - saving
    with open(run.history, "a") as handle:
        handle.write(json.dumps(row, allow_nan=False) + "\n")
    for hook in hooks:
        hook.row(run.run_dir, row)
