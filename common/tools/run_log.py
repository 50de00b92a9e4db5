"""A run's metrics on disk: `metrics.jsonl` and TensorBoard event files under `tensorboard/`.

Every metrics message becomes one JSON line `{"time", "service", "id", ...values}` and one TensorBoard
scalar per value, tagged `<id>/<name>` (for example `learner/loss`, `evaluator/eval_return_mean`,
`collector-0/env_steps`), so that each process of the run is one group of charts. The step of a scalar:

- learner: its `learner_step`;
- evaluator and collectors: the run's total env steps, the sum over collectors of their latest
  cumulative `env_steps` (the x-axis of the LightZero paper's learning curves); for an evaluation, the
  total when its weights version was first reported by the learner (`EnvSteps.at_version`);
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
SESSION_KEY = "session_start"  # in the launcher's record at the start of each launch of a run


class EnvSteps:
    """A run's total env steps from its collectors' cumulative counts, across restarts.

    Each collector process counts from 0. A new launch of the run (the launcher's `session_start`
    record: `zenzero launch --resume`) or a count that goes down (a collector started again under the
    same id) banks what the earlier processes had counted, so the total never goes back.

    It also notes the total when each weights version first shows in the learner's records, so that an
    evaluation (which runs behind the learner) can be placed at the env steps its weights were trained on.
    """

    def __init__(self):
        self.latest: dict[str, float] = {}
        self.banked = 0.0
        self.sessions = 0  # launches of the run seen
        self.version_steps: dict[int, int] = {}  # weights version -> total env steps when first reported

    def at_version(self, version: int | None) -> int:
        """Returns the env steps when weights `version` was first reported by the learner (to within one
        learner metrics interval), or the current total when it is unknown."""
        known = [v for v in self.version_steps if version is not None and v >= version]
        return self.version_steps[min(known)] if known else self.total

    @property
    def total(self) -> int:
        return int(self.banked + sum(self.latest.values()))

    def update(self, record: dict) -> None:
        """Takes one metrics record ({"service", "id", ...values})."""
        if record.get("service") == "launcher" and SESSION_KEY in record:
            self.sessions += 1
            self.banked += sum(self.latest.values())
            self.latest.clear()
        elif record.get("service") == "learner" and isinstance(record.get("weights_version"), int):
            self.version_steps.setdefault(record["weights_version"], self.total)
        elif record.get("service") == "collector" and isinstance(record.get("env_steps"), (int, float)):
            count, before = float(record["env_steps"]), self.latest.get(record["id"], 0.0)
            if count < before:
                self.banked += before
            self.latest[record["id"]] = count


def read_jsonl(path: Path) -> list[dict]:
    """Returns the metrics records of a metrics.jsonl ([] when there is none); a line that does not parse
    (the last line of a killed run may be half written) is skipped."""
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return []
    records = []
    for line in lines:
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and "service" in record and "id" in record:
            records.append(record)
    return records


class RunLog:
    """Appends a run's metrics records to `metrics.jsonl` and to TensorBoard scalars."""

    def __init__(self, run_dir: str | Path, flush_s: float = FLUSH_S):
        from torch.utils.tensorboard import SummaryWriter  # imported here: it pulls in torch

        self.run_dir = Path(run_dir)
        self.flush_s = flush_s
        self.steps = EnvSteps()
        path = self.run_dir / "metrics.jsonl"
        for record in read_jsonl(path):  # a resumed run's steps go on from where they were
            self.steps.update(record)
        self.jsonl = path.open("a")
        # the writer's own thread flushes every flush_s seconds, even while no message arrives
        self.writer = SummaryWriter(str(self.run_dir / "tensorboard"), flush_secs=max(1, round(flush_s)))
        self.opened = time.time()
        self.last_flush = time.monotonic()
        self.write("launcher", "launcher", {SESSION_KEY: self.steps.sessions + 1})

    @property
    def env_steps(self) -> int:
        """Returns the run's total env steps (see `EnvSteps`)."""
        return self.steps.total

    def write(self, service: str, sender: str, values: dict, now: float | None = None) -> dict:
        """Writes one metrics message of `sender` (a process of `service`); returns its JSON record."""
        now = time.time() if now is None else now
        record = {"time": now, "service": service, "id": sender, **values}
        self.jsonl.write(json.dumps(record) + "\n")
        self.steps.update(record)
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
        if service == "evaluator" and isinstance(values.get("model_version"), int):
            return self.steps.at_version(values["model_version"])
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
