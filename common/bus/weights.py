"""Publishing weights (learner) and following them (collectors, evaluator, reanalyzers)."""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from zenzero.bus import topics
from zenzero.bus.messages import Weights
from zenzero.bus.runtime import ServiceRuntime


class WeightsHolder(Protocol):
    """What follows the weights (`zenzero.models.inference.InferenceModel`): the version it holds, a check
    of published parameters (raising ValueError saying what does not fit) and a load."""

    version: int
    learner_step: int

    def check(self, params: dict) -> None: ...
    def load(self, params: dict, version: int, learner_step: int) -> None: ...


class WeightsPublisher:
    """Publishes versioned weights on `weights` and answers `weights/latest` for late joiners."""

    def __init__(self, runtime: ServiceRuntime):
        self.runtime = runtime
        self.publisher = runtime.bus.publisher(topics.WEIGHTS, reliable=True)
        self.queryable = runtime.bus.queryable(topics.WEIGHTS_LATEST)
        self.latest: bytes | None = None
        self.version = -1
        self.served = 0  # weights/latest queries answered
        self.published_step = -1

    def publish(self, params: dict[str, np.ndarray], learner_step: int) -> int:
        """Publishes parameters (float32 arrays by name) with the next version; returns that version."""
        self.version += 1
        message = Weights(sender=self.runtime.ident, version=self.version, learner_step=learner_step,
                          params=params)
        self.latest = message.to_bytes()
        self.publisher.put(self.latest)
        self.published_step = learner_step
        return self.version

    def serve(self) -> None:
        """Answers the pending `weights/latest` queries (call it from the service loop)."""
        while (query := self.queryable.try_recv()) is not None:
            if self.latest is not None:
                query.reply(query.key_expr, self.latest)
                self.served += 1
            else:
                query.reply_err(b"no weights published yet")


class WeightsFollower:
    """Keeps a model on the newest weights of the run.

    Every weights message received is validated against the model (and counted if dropped); the newest
    valid one is loaded when the service calls `poll`.
    """

    def __init__(self, runtime: ServiceRuntime, model: WeightsHolder):
        self.runtime = runtime
        self.model = model
        self.subscriber = runtime.bus.subscriber(topics.WEIGHTS, capacity=64, drop_oldest=True)  # the newest wins
        self.has_weights = False
        self._pending: Weights | None = None  # the newest valid weights received and not loaded yet

    def _check(self, payload: bytes) -> Weights | None:
        weights = self.runtime.receive_payload(payload, Weights)
        if weights is None:
            return None
        try:
            self.model.check(weights.params)
        except ValueError as exc:
            self.runtime.drops.drop(Weights.KIND, str(exc))
            return None
        return weights

    def _is_newer(self, weights: Weights) -> bool:
        return (not self.has_weights or weights.version > self.model.version
                or weights.learner_step > self.model.learner_step)

    def _load(self, weights: Weights | None) -> bool:
        if weights is None or not self._is_newer(weights):
            return False
        self.model.load(weights.params, weights.version, weights.learner_step)
        self.has_weights = True
        return True

    def wait_initial(self) -> bool:
        """Waits until the learner's weights are loaded; returns False if the service stopped first."""
        logged = False
        while self.runtime.running:
            if self.poll():
                return True
            for reply in self.runtime.bus.get(topics.WEIGHTS_LATEST, timeout=2.0):
                if reply.ok is not None and self._load(self._check(reply.ok.payload.to_bytes())):
                    return True
            if not logged:
                self.runtime.log.info("waiting for the learner's weights")
                logged = True
            time.sleep(0.2)
        return False

    def _receive(self) -> None:
        while (sample := self.subscriber.try_recv()) is not None:
            weights = self._check(sample.payload.to_bytes())
            if weights is not None and (self._pending is None or weights.version >= self._pending.version):
                self._pending = weights

    def newer_waiting(self) -> bool:
        """Returns whether weights newer than the model's were received (the next `poll` loads them)."""
        self._receive()
        return self._pending is not None and self._is_newer(self._pending)

    def poll(self) -> bool:
        """Loads the newest valid weights received since the last call; returns whether it loaded any."""
        self._receive()
        newest, self._pending = self._pending, None
        return self._load(newest)
