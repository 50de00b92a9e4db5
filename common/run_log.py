"""A run's metrics on disk: `metrics.jsonl` and TensorBoard event files under `tensorboard/`.

Every metrics message becomes one JSON line `{"time", "service", "id", ...values}` and one TensorBoard
scalar per value, tagged `<id>/<name>` (for example `learner/loss`, `evaluator/eval_return_mean`,
`collector-0/env_steps`), so that each process of the run is one group of charts. The step of a scalar:

- learner: its `learner_step`;
- evaluator and collectors: the run's total env steps, the sum over collectors of their latest
  cumulative `env_steps` (the x-axis of the LightZero paper's learning curves);
- every other service (arranger, reanalyzers, ...): whole seconds since the log was opened.

Each event also carries the message's wall time, so TensorBoard's "Relative" and "Wall" x-axes show any
tag against time. Events and JSON lines reach the disk at least every `flush_s` seconds, so that a live
`tensorboard --logdir RUN_DIR/tensorboard` or `zenzero plot` sees the run as it goes.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

FLUSH_S = 5.0


class RunLog:
    """Appends a run's metrics records to `metrics.jsonl` and to TensorBoard scalars."""

    def __init__(self, run_dir: str | Path, flush_s: float = FLUSH_S):
        from torch.utils.tensorboard import SummaryWriter  # imported here: it pulls in torch

        self.run_dir = Path(run_dir)
        self.flush_s = flush_s
        self.jsonl = (self.run_dir / "metrics.jsonl").open("a")
        # the writer's own thread flushes every flush_s seconds, even while no message arrives
        self.writer = SummaryWriter(str(self.run_dir / "tensorboard"), flush_secs=max(1, round(flush_s)))
        self.opened = time.time()
        self.last_flush = time.monotonic()
        self.collector_steps: dict[str, float] = {}

    @property
    def env_steps(self) -> int:
        """Returns the run's total env steps: the sum of the collectors' latest counts."""
        return int(sum(self.collector_steps.values()))

    def write(self, service: str, sender: str, values: dict, now: float | None = None) -> dict:
        """Writes one metrics message of `sender` (a process of `service`); returns its JSON record."""
        now = time.time() if now is None else now
        record = {"time": now, "service": service, "id": sender, **values}
        self.jsonl.write(json.dumps(record) + "\n")
        if service == "collector" and "env_steps" in values:
            self.collector_steps[sender] = values["env_steps"]
        step = self.step_of(service, values, now)
        for name, value in values.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
                self.writer.add_scalar(f"{sender}/{name}", value, global_step=step, walltime=now)
        if time.monotonic() - self.last_flush >= self.flush_s:
            self.flush()
        return record

    def step_of(self, service: str, values: dict, now: float) -> int:
        """Returns the TensorBoard step of a message of `service` (see the module's docstring)."""
        if service == "learner" and "learner_step" in values:
            return int(values["learner_step"])
        if service in ("evaluator", "collector"):
            return self.env_steps
        return int(now - self.opened)

    def flush(self) -> None:
        """Writes what is buffered to both files."""
        self.jsonl.flush()
        self.writer.flush()
        self.last_flush = time.monotonic()

    def close(self) -> None:
        """Flushes and closes both files."""
        self.jsonl.close()
        self.writer.close()
