"""Learner: trains the MuZero networks on the arranger's batches and publishes versioned weights."""

from __future__ import annotations

import time
from pathlib import Path

import torch

from zenzero import bus as topics
from zenzero.checkpoint import read_checkpoint, save_checkpoint
from zenzero.config import Config
from zenzero.envs import env_spec
from zenzero.learning import MuZeroTrainer
from zenzero.messages import Batch, BatchRequest, Priorities
from zenzero.service import ServiceRuntime
from zenzero.weights import WeightsPublisher


def resume(trainer: MuZeroTrainer, path: Path) -> int:
    """Loads a learner checkpoint into the trainer; returns the weights version it had published.
    Raises ValueError saying what is wrong with the file."""
    state = read_checkpoint(path)
    trainer.load_state(state)
    version = state.get("weights_version", -1)
    return version if isinstance(version, int) else -1


def run(config: Config, ident: str | None, connect: list[str] | None, run_dir: str | None) -> int:
    torch.set_num_threads(1)
    runtime = ServiceRuntime("learner", ident, config, connect)
    try:
        spec = env_spec(config.env)
        lcfg = config.learner
        trainer = MuZeroTrainer(spec, config.algorithm, lcfg, seed=config.run.seed)
        weights = WeightsPublisher(runtime)
        priorities = runtime.bus.publisher(topics.PRIORITIES, reliable=False)
        out = Path(run_dir) if run_dir else None
        checkpoint = out / "learner" / "checkpoint.pt" if out else None
        if checkpoint is not None and checkpoint.exists():
            try:
                weights.version = resume(trainer, checkpoint)
            except ValueError as exc:
                runtime.log.error("cannot resume from %s: %s (move it away to start from scratch)", checkpoint, exc)
                return 2
            runtime.log.info("resumed from %s: learner step %d, weights version %d", checkpoint, trainer.step,
                             weights.version)
        weights.publish(trainer.net, trainer.step)
        request = BatchRequest(sender=runtime.ident, batch_size=lcfg.batch_size).to_bytes()
        if not runtime.wait_for_member("arranger", "the arranger"):
            return 0
        pending = runtime.bus.get(topics.BATCH, payload=request, timeout=lcfg.batch_timeout_s)
        losses: dict = {}
        last_metrics, window_start, window_steps, waits = time.monotonic(), time.monotonic(), 0, 0
        while runtime.running:
            weights.serve()
            batch, error = None, None
            for reply in pending:
                if reply.ok is not None:
                    batch = runtime.receive(reply.ok, Batch, spec)
                else:
                    error = reply.err.payload.to_bytes().decode(errors="replace")
            pending = runtime.bus.get(topics.BATCH, payload=request, timeout=lcfg.batch_timeout_s)
            if batch is not None:
                losses, new_priorities = trainer.train_step(batch)
                priorities.put(Priorities(sender=runtime.ident, batch_id=batch.batch_id, positions=batch.positions,
                                          priorities=new_priorities).to_bytes())
                window_steps += 1
                if trainer.step % lcfg.publish_interval == 0:
                    weights.publish(trainer.net, trainer.step)
                if out is not None and trainer.step % lcfg.checkpoint_interval == 0:
                    save_checkpoint({**trainer.state(), "weights_version": weights.version}, checkpoint)
                if lcfg.max_steps and trainer.step >= lcfg.max_steps:
                    runtime.stop(f"reached learner.max_steps = {lcfg.max_steps}")
            else:
                waits += 1
                if waits == 1 or waits % 20 == 0:
                    runtime.log.info("no batch yet: %s", error or "no valid answer from the arranger")
                time.sleep(0.25)
            now = time.monotonic()
            if now - last_metrics >= lcfg.metrics_interval_s:
                rate = window_steps / (now - window_start)
                runtime.publish_metrics({"learner_step": trainer.step, "steps_per_s": rate,
                                         "weights_version": weights.version, "weights_latest_served": weights.served,
                                         **losses})
                last_metrics, window_start, window_steps = now, now, 0
        if weights.published_step != trainer.step:
            weights.publish(trainer.net, trainer.step)  # the final weights, for the evaluator's last round
        runtime.publish_metrics({"learner_step": trainer.step, "weights_version": weights.version,
                                 "weights_latest_served": weights.served, **losses})
        if out is not None:
            save_checkpoint({**trainer.state(), "weights_version": weights.version}, checkpoint)
            save_checkpoint({"net": trainer.net.state_dict(), "version": weights.version, "step": trainer.step},
                            out / "weights_final.pt")
            runtime.log.info("saved final weights (step %d) to %s", trainer.step, out / "weights_final.pt")
        return 0
    finally:
        runtime.close()
