"""What happens after each iteration besides the checkpoint and history.jsonl, which the trainer
always writes (resume depends on them): callbacks. A callback sees each run start, with the
history rows it already has (so a resumed run's view is whole and no row is seen twice), each new
row, and the end with the summary (None if the run was interrupted). TensorBoard is the built-in
one (`tensorboard=true`); pass your own to pgn.trainer.loop.train(cfg, run_dir, callbacks=[...]).
"""

from __future__ import annotations

import json
from pathlib import Path

from pgn.trainer.provenance import as_markdown

# history keys that are no scalars
NOT_SCALARS = ("iteration", "seed/direction", "seed/step", "params", "step/reason", "stopped")


class Callback:
    """The three events of one run (run_dir: the run's, or a lane's, directory); each a no-op."""

    def start(self, run_dir: Path, rows: list[dict], provenance: dict) -> None:
        """The run begins or resumes: rows are its history so far (the first row at least)."""

    def row(self, run_dir: Path, row: dict) -> None:
        """A history row was written (after its checkpoint)."""

    def end(self, run_dir: Path, summary: dict | None, iteration: int) -> None:
        """The run finished (summary) or stopped early on a signal or an error (None)."""


class TensorBoard(Callback):
    """Every history row's scalars against iteration, and the objective again against samples
    (for estimators that draw them), with the hparams and provenance, in one event file under
    run_dir/tb and no sub-runs. The event file is a view of history.jsonl: a resumed run rewrites
    it from the history (repaired to the checkpoint), so no point is lost or repeated."""

    def __init__(self, hparams: dict):
        self.writer, self.hparams, self.samples = None, hparams, 0

    def start(self, run_dir: Path, rows: list[dict], provenance: dict) -> None:
        from torch.utils.tensorboard import SummaryWriter

        for old in (run_dir / "tb").glob("events.out.tfevents.*"):
            old.unlink()
        self.writer = SummaryWriter(str(run_dir / "tb"))
        self.writer.add_text("provenance", as_markdown(provenance), 0)
        config = json.dumps(provenance["config"], indent=1)
        self.writer.add_text("config", "```\n" + config + "\n```")
        experiment, begin, _ = self._hparams()
        self.writer.file_writer.add_summary(experiment)
        self.writer.file_writer.add_summary(begin)
        for row in rows:
            self._scalars(row)
        self.writer.flush()

    def row(self, run_dir: Path, row: dict) -> None:
        self._scalars(row)
        self.writer.flush()

    def _scalars(self, row: dict) -> None:
        """The estimate describes w_k-1, where it was made (logged at k - 1 and the samples
        before it); everything else describes w_k."""
        k, samples, before = row["iteration"], row["samples/total"], self.samples
        for tag, value in row.items():
            if value is None or tag in NOT_SCALARS or tag == "samples/total" and k > 0:
                continue
            at = (k - 1, before) if tag.startswith("objective/estimate") else (k, samples)
            self.writer.add_scalar(tag, float(value), at[0])
            if tag.startswith("objective/") and at[1] > 0:
                self.writer.add_scalar(f"by_samples/{tag}", float(value), at[1])
        self.writer.add_scalar("samples/total", float(samples), k)
        self.samples = samples

    def _hparams(self):
        from torch.utils.tensorboard.summary import hparams

        return hparams(self.hparams, {"final/objective": 0.0})

    def end(self, run_dir: Path, summary: dict | None, iteration: int) -> None:
        if self.writer is None:
            return
        if summary is not None:
            self.writer.add_scalar("final/objective", summary["objective"], iteration)
            for key, value in summary["evaluation"].items():
                self.writer.add_scalar(f"final/{key}", value, iteration)
            self.writer.file_writer.add_summary(self._hparams()[2])
        self.writer.close()


def hparams(cfg, env) -> dict:
    """The run's hparams for TensorBoard: optimiser, step, seeds, length and the env's scalars."""
    flat = {
        "optimiser": cfg.optimiser.name,
        "step": cfg.step.name,
        "repetition": cfg.seeds.repetition,
        "master_seed": cfg.seeds.master,
        "iterations": cfg.iterations,
    }
    flat.update({f"env.{k}": v for k, v in vars(env).items() if isinstance(v, int | float | str)})
    return flat
