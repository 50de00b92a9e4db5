"""Learner: trains the networks on the arranger's batches and publishes versioned weights and priorities."""

from __future__ import annotations

import time

from zenzero.algorithms import make_trainer
from zenzero.bus import topics
from zenzero.bus.messages import Batch, BatchRequest, Priorities
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.weights import WeightsPublisher
from zenzero.config import ConfigError
from zenzero.config.seeds import service_seed
from zenzero.learning.checkpoint import LearnerCheckpoints
from zenzero.models.params import export_params
from zenzero.models.registry import configure_torch


def run(runtime: ServiceRuntime) -> int:
    configure_torch()
    config, lcfg, spec = runtime.config, runtime.config.learner, runtime.spec
    try:
        trainer = make_trainer(spec, config, seed=service_seed(config.run.seed, "learner"))
    except ConfigError as exc:
        runtime.log.error("config error: %s", exc)
        return 2
    weights = WeightsPublisher(runtime)
    priorities = runtime.bus.publisher(topics.PRIORITIES, reliable=False)
    files = LearnerCheckpoints(runtime.run_dir) if runtime.run_dir else None
    if files is not None:
        try:
            resumed = files.resume(trainer)
        except ValueError as exc:
            runtime.log.error("cannot resume from %s: %s (move it away to start from scratch)", files.checkpoint, exc)
            return 2
        if resumed is not None:
            version, clean = resumed
            if not clean:  # it died after a periodic checkpoint: skip the versions it may have published since
                version += -(-lcfg.checkpoint_interval // lcfg.publish_interval)
            weights.version = version
            runtime.log.info("resumed from %s: learner step %d, weights version %d", files.checkpoint, trainer.step,
                             weights.version)
    weights.publish(export_params(trainer.net), trainer.step)
    request = BatchRequest(sender=runtime.ident, batch_size=lcfg.batch_size, extras=list(trainer.extras)).to_bytes()
    if not runtime.wait_for_member("arranger", "the arranger"):
        return 0
    pending = runtime.bus.get(topics.BATCH, payload=request, timeout=lcfg.batch_timeout_s)
    losses: dict = {}
    metrics, window_start, window_steps, waits = runtime.every(lcfg.metrics_interval_s), time.monotonic(), 0, 0

    def values() -> dict:
        return {"learner_step": trainer.step, "weights_version": weights.version,
                "weights_latest_served": weights.served, **losses}

    while runtime.running:
        weights.serve()
        batch, error = None, None
        # the first valid batch is taken (a queryable answering late or never is not waited for); while none is
        # there, late joiners' queries for the weights are answered
        for reply in runtime.bus.replies(pending, weights.serve, stop=lambda: not runtime.running):
            if reply.ok is not None:
                batch = runtime.receive(reply.ok, Batch, spec)
                if batch is not None:
                    break
            else:
                error = reply.err.payload.to_bytes().decode(errors="replace")
        pending = runtime.bus.get(topics.BATCH, payload=request, timeout=lcfg.batch_timeout_s)  # one request ahead
        if batch is not None and not set(trainer.extras) <= set(batch.extras):
            runtime.log.warning("dropped batch %d: it lacks %s, which the loss needs", batch.batch_id,
                                ", ".join(sorted(set(trainer.extras) - set(batch.extras))))
            batch = None
        if batch is not None:
            losses, new_priorities = trainer.train_step(batch)
            priorities.put(Priorities(sender=runtime.ident, batch_id=batch.batch_id, positions=batch.positions,
                                      priorities=new_priorities).to_bytes())
            window_steps += 1
            if trainer.step % lcfg.publish_interval == 0:
                weights.publish(export_params(trainer.net), trainer.step)
            if files is not None and trainer.step % lcfg.checkpoint_interval == 0:
                try:
                    files.save(trainer, weights.version)
                except OSError as exc:  # a full or unwritable disk: training goes on, the next one is tried
                    runtime.log.error("%s; the previous checkpoint is kept, the next is due in %d steps", exc,
                                      lcfg.checkpoint_interval)
            if lcfg.max_steps and trainer.step >= lcfg.max_steps:
                runtime.stop(f"reached learner.max_steps = {lcfg.max_steps}")
        else:
            waits += 1
            if waits == 1 or waits % 20 == 0:
                runtime.log.info("no batch yet: %s", error or "no valid answer from the arranger")
            time.sleep(0.25)
        if metrics.due():
            now = time.monotonic()
            runtime.publish_metrics({**values(), "steps_per_s": window_steps / (now - window_start)})
            window_start, window_steps = now, 0
    if weights.published_step != trainer.step:
        weights.publish(export_params(trainer.net), trainer.step)  # the final weights, for the evaluator's last round
    runtime.publish_metrics(values())
    if files is not None:
        try:
            files.save(trainer, weights.version, clean_stop=True)
            files.save_final(trainer, weights.version)
        except OSError as exc:
            runtime.log.error("%s: the run resumes from its previous checkpoint", exc)
            return 1
        runtime.log.info("saved final weights (step %d) to %s", trainer.step, files.final)
    return 0
