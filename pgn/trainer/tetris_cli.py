"""The `pgn-tetris` command: play and watch Tetris policies.

pgn-tetris play FILE [--games N] [--width W] [--height H] [--seed S] [--json]
    the greedy policy of an MDPTetris feature file (pgn.envs.tetris.policy_file) on N fresh
    games: mean lines per game and its standard error (--json: one JSON object)
pgn-tetris watch RUN_DIR_OR_FILE [--seed S] [--mode greedy|gibbs] [--placements N]
                 [--delay SECONDS] [--png FILE] [--gif FILE] [--frames K]
    one game, drawn in the terminal; a run directory's final (or latest) weights or a feature
    file; optionally saved as a PNG strip of K boards or as an animated GIF

Games are seeded per game (game_seeds), so N games are the first N games of any larger batch with
the same seed, and the result does not depend on the thread count or the chunking behind the
progress bar.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from pgn.core.standard_error import mean_and_stderr
from pgn.envs.tetris import game_seeds, play, replay
from pgn.envs.tetris.policy_file import PolicyFileError, read
from pgn.trainer.arguments import at_least, non_negative, output_file, seed
from pgn.trainer.config import RunError
from pgn.trainer.saved import saved_config, saved_params

CHUNK = 2000  # games per kernel call: the progress bar's step


@dataclass(frozen=True)
class Policy:
    """What `play` needs besides the seeds: weights (d,), the feature set and the rules."""

    weights: np.ndarray
    feature_set: str
    width: int
    height: int
    reward_weight: float = 0.0
    overflow: str = "illegal"
    source: str = ""

    def rules(self) -> dict:
        return {
            "feature_set": self.feature_set,
            "width": self.width,
            "height": self.height,
            "reward_weight": self.reward_weight,
            "overflow": self.overflow,
        }


def file_policy(path: Path, width: int, height: int) -> Policy:
    spec = read(path)
    return Policy(
        spec.weights(width), "all", width, height, spec.reward_weight, spec.overflow, str(path)
    )


def run_policy(run_dir: Path) -> Policy:
    """A Tetris run's final parameters (summary.json) or, if unfinished, its latest checkpoint."""
    cfg = saved_config(run_dir)
    if cfg.env.name != "tetris":
        raise RunError(f"{run_dir} is a {cfg.env.name} run, not a Tetris one")
    which, params, _ = saved_params(run_dir)
    env = cfg.env
    return Policy(
        params.numpy(), env.features, env.width, env.height, source=f"{run_dir} ({which})"
    )


def _check_board(width: int, height: int) -> None:
    if not 4 <= width <= 30 or not 4 <= height <= 58:
        raise RunError(
            f"board {width} x {height}: the width must lie in [4, 30], the height in [4, 58]"
        )


def play_file(path: Path, games: int, width: int, height: int, seed: int, threads: int, bar: bool):
    """Greedy play of a feature file: dict with games, mean_lines, stderr, placements_per_s (of
    the games alone, after one game that loads the compiled kernel), ..."""
    if games < 2:
        raise RunError(f"--games must be >= 2 (a standard error needs two games), got {games}")
    _check_board(width, height)
    policy = file_policy(path, width, height)
    seeds = game_seeds(seed, games)
    lines, placements = [], 0
    play(policy.weights, seeds[:1], mode="greedy", threads=threads, **policy.rules())  # compiled
    start = time.perf_counter()  # placements_per_s times the games alone
    with tqdm(total=games, unit="game", disable=not bar, leave=False) as progress:
        for first in range(0, games, CHUNK):
            chunk = seeds[first : first + CHUNK]
            played = play(policy.weights, chunk, mode="greedy", threads=threads, **policy.rules())
            lines.append(played.lines)
            placements += int(played.placements.sum())
            progress.update(len(chunk))
    seconds = time.perf_counter() - start
    lines = np.concatenate(lines).astype(np.float64)
    return {
        "file": str(path),
        "games": games,
        "width": width,
        "height": height,
        "seed": seed,
        "mean_lines": mean_and_stderr(lines)[0],
        "stderr": mean_and_stderr(lines)[1],
        "min_lines": int(lines.min()),
        "max_lines": int(lines.max()),
        "placements": placements,
        "seconds": seconds,
        "placements_per_s": placements / seconds,
        "threads": threads,
    }


def draw(grid: np.ndarray) -> str:
    """A board (H, W) bool as text, the top row first, framed."""
    rows = ["|" + "".join("[]" if cell else " ." for cell in row) + "|" for row in grid[::-1]]
    return "\n".join(rows + ["+" + "--" * grid.shape[1] + "+"])


def _save_pictures(boards: np.ndarray, png: Path | None, gif: Path | None, frames: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    if png is not None:
        picks = np.unique(np.linspace(0, len(boards) - 1, frames).round().astype(int))
        fig, axes = plt.subplots(1, len(picks), figsize=(1.2 * len(picks), 2.6), squeeze=False)
        for ax, i in zip(axes[0], picks, strict=True):
            ax.imshow(boards[i], cmap="Greys", origin="lower", vmin=0, vmax=1)
            ax.set_title(f"{i}", fontsize=8)
            ax.set_xticks([]), ax.set_yticks([])
        fig.savefig(png, dpi=120, bbox_inches="tight")
        plt.close(fig)
    if gif is not None:
        fig, ax = plt.subplots(figsize=(2, 3.6))
        image = ax.imshow(boards[0], cmap="Greys", origin="lower", vmin=0, vmax=1)
        ax.set_xticks([]), ax.set_yticks([])

        def show(i):
            image.set_data(boards[i])
            ax.set_title(f"placement {i}", fontsize=8)
            return (image,)

        FuncAnimation(fig, show, frames=len(boards)).save(gif, writer=PillowWriter(fps=10))
        plt.close(fig)


def watch(options) -> str:
    """Play one game, draw it, and return the closing line."""
    source = Path(options.policy)
    if source.is_dir():
        policy = run_policy(source)
    else:
        _check_board(options.width, options.height)
        policy = file_policy(source, options.width, options.height)
    if options.mode == "gibbs" and policy.feature_set == "all":
        raise RunError(
            "--mode gibbs: a feature file is a greedy policy (reward and game-over rules)"
        )
    if options.placements < 1:
        raise RunError(f"--placements must be >= 1, got {options.placements}")
    played = play(
        policy.weights,
        game_seeds(options.seed, 1),
        mode=options.mode,
        max_placements=options.placements,
        record=options.placements,
        **policy.rules(),
    )
    boards = replay(played.slots[0], policy.width, policy.height)
    live = sys.stdout.isatty() and options.delay > 0
    for i, grid in enumerate(boards):
        if live or i == len(boards) - 1:
            prefix = "\x1b[H\x1b[2J" if live else ""
            print(f"{prefix}placement {i}\n{draw(grid)}", flush=True)
            if live:
                time.sleep(options.delay)
    if options.png is not None or options.gif is not None:
        _save_pictures(boards, options.png, options.gif, options.frames)
    capped = " (stopped at --placements)" if played.capped[0] else ""
    return (
        f"pgn-tetris: {policy.source}: {int(played.lines[0])} lines in "
        f"{int(played.placements[0])} placements{capped}, {options.mode} play, seed {options.seed}"
    )


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pgn-tetris", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--width", type=int, default=10)
    common.add_argument("--height", type=int, default=20)
    common.add_argument("--seed", type=seed, default=0)
    p = commands.add_parser("play", parents=[common], help="mean lines of a feature file's policy")
    p.add_argument("file", type=Path)
    p.add_argument("--games", type=at_least(2), default=1000)
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    w = commands.add_parser("watch", parents=[common], help="draw one game")
    w.add_argument("policy", help="a pgn Tetris run directory or an MDPTetris feature file")
    w.add_argument("--mode", choices=("greedy", "gibbs"), default="greedy")
    w.add_argument("--placements", type=at_least(1), default=500, help="stop after this many")
    w.add_argument(
        "--delay", type=non_negative, default=0.05, help="seconds per frame on a terminal"
    )
    w.add_argument("--png", type=output_file, help="save a strip of --frames boards")
    w.add_argument("--gif", type=output_file, help="save the game as an animated GIF")
    w.add_argument("--frames", type=at_least(1), default=8)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        options = _parser().parse_args(argv)
    except SystemExit as done:  # argparse named the bad argument (exit 2), or printed --help
        return int(done.code or 0)
    try:
        if options.command == "play":
            threads = options.threads
            if not 1 <= threads <= (os.cpu_count() or 1):
                raise RunError(f"--threads must lie in [1, {os.cpu_count()}], got {threads}")
            result = play_file(
                options.file,
                options.games,
                options.width,
                options.height,
                options.seed,
                threads,
                sys.stderr.isatty() and not options.json,
            )
            if options.json:
                print(json.dumps(result))
            else:
                print(
                    f"pgn-tetris: {result['file']}: {result['mean_lines']:.2f} ± "
                    f"{result['stderr']:.2f} lines per game (s.e.) over {result['games']:,} games "
                    f"on {result['width']} x {result['height']}, seed {result['seed']}; "
                    f"{result['placements_per_s']:,.0f} placements/s"
                )
        else:
            print(watch(options))
    except (RunError, PolicyFileError) as error:
        print(f"pgn-tetris: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
