"""The learner's checkpoints (torch files): written atomically, read without running code from them.

In a run directory: `learner/checkpoint.pt` (weights, optimiser, step, weights version; what a resumed
run continues from), `weights_final.pt` (weights, version and step; what `zenzero eval` plays) and the
evaluator's `weights_best.pt` (the weights of the highest mean eval return so far, with that return).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
from pathlib import Path

import torch


def save_checkpoint(state: dict, path: Path) -> None:
    """Writes a torch checkpoint so that a crash or a full disk mid-write leaves the previous file intact;
    raises OSError (the partial file removed) when it cannot be written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        torch.save(state, tmp)
        os.replace(tmp, path)
    except (OSError, RuntimeError) as exc:  # torch reports a failed write as RuntimeError
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise OSError(f"cannot write {path}: {exc}") from None


def save_weights(path: Path, net: torch.nn.Module, version: int, step: int, **extra) -> None:
    """Writes a network's weights as `zenzero eval` reads them ({"net", "version", "step"} and `extra`)."""
    save_checkpoint({"net": net.state_dict(), "version": version, "step": step, **extra}, path)


def read_checkpoint(path: Path):
    """Returns what a torch checkpoint holds (tensors and plain values only); raises ValueError saying why
    it cannot be read."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several unrelated types for a damaged or foreign file
        first_line = (str(exc).splitlines() or [""])[0][:160]
        raise ValueError(f"not a torch checkpoint file (torch.load with weights_only=True failed: "
                         f"{type(exc).__name__}: {first_line})") from None


class LearnerCheckpoints:
    """The learner's files in a run directory."""

    def __init__(self, run_dir: Path):
        self.checkpoint = Path(run_dir) / "learner" / "checkpoint.pt"
        self.final = Path(run_dir) / "weights_final.pt"

    def resume(self, trainer) -> tuple[int, bool] | None:
        """Loads the checkpoint into the trainer if there is one; returns the weights version it had published
        and whether it was saved at a clean stop (False: a periodic one, after which the learner may have
        published more versions before it died); None without a checkpoint. Raises ValueError saying what is
        wrong with the file."""
        if not self.checkpoint.exists():
            return None
        state = read_checkpoint(self.checkpoint)
        trainer.load_state(state)
        version = state.get("weights_version", -1)
        return (version if isinstance(version, int) else -1), state.get("clean_stop") is True

    def save(self, trainer, weights_version: int, clean_stop: bool = False) -> None:
        save_checkpoint({**trainer.state(), "weights_version": weights_version, "clean_stop": clean_stop},
                        self.checkpoint)

    def save_final(self, trainer, weights_version: int) -> None:
        save_weights(self.final, trainer.net, weights_version, trainer.step)


class BestWeights:
    """`weights_best.pt` in a run directory: the evaluator's copy of the weights whose evaluation scored the
    highest mean return so far (weights, version, step, eval return), so that a run whose returns swing
    keeps the weights that reached its best (or its goal), not only its last. A resumed run goes on from the
    saved return; a file that cannot be read is reported and replaced by the next evaluation."""

    def __init__(self, run_dir: Path, log: logging.Logger):
        self.path, self.log = Path(run_dir) / "weights_best.pt", log
        self.eval_return = -math.inf
        if self.path.exists():
            try:
                saved = read_checkpoint(self.path)
                value = saved.get("eval_return") if isinstance(saved, dict) else None
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ValueError(f"no finite 'eval_return' in it (found {value!r})")
                self.eval_return = float(value)
            except ValueError as exc:
                log.warning("%s is not used: %s; the next evaluation replaces it", self.path, exc)

    def offer(self, net: torch.nn.Module, version: int, step: int, eval_return: float) -> bool:
        """Saves the weights if `eval_return` beats the best so far; returns whether it did. A failed write is
        logged, not raised: the evaluation goes on."""
        if not eval_return > self.eval_return:
            return False
        try:
            save_weights(self.path, net, version, step, eval_return=float(eval_return))
        except OSError as exc:
            self.log.warning("best weights not saved: %s", exc)
            return False
        self.eval_return = float(eval_return)
        return True
