"""The one place a network is built: `make_model(spec, config)`.

`algorithm.network` names a network of `NETWORKS` or a `module:Class` of your own; either is a class
taking (EnvSpec, AlgorithmConfig, needs) that implements `zenzero.models.protocol.Network`, `needs` being
the capabilities (`zenzero.models.capabilities`) its algorithm uses, which it builds the parts of. A new network is one
file, one line here and one in `capabilities.BUILT_IN` (what it can do, for the launcher's checks; a test
holds the two together).
"""

from __future__ import annotations

import importlib

import torch

from zenzero.config import Config, ConfigError
from zenzero.models.inference import InferenceModel
from zenzero.models.mlp import MLPNetwork
from zenzero.models.parts import zero_last_layers
from zenzero.models.resnet import ResNetNetwork
from zenzero.models.sets import SetNetwork
from zenzero.specs import EnvSpec

NETWORKS: dict[str, type] = {
    "mlp": MLPNetwork,        # vector observations
    "resnet": ResNetNetwork,  # images and board planes [C, H, W]
    "set": SetNetwork,        # tables of entities [E, F] (GoBigger)
}


def network_class(name: str) -> type:
    """Returns the network class `algorithm.network` names; raises ConfigError if there is none."""
    if name in NETWORKS:
        return NETWORKS[name]
    module_name, sep, class_name = name.partition(":")
    if sep:
        try:
            return getattr(importlib.import_module(module_name), class_name)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"algorithm.network: cannot import {name!r}: {exc}") from None
    raise ConfigError(f"algorithm.network: unknown network {name!r} (known: {', '.join(NETWORKS)}, or "
                      "module:Class of your own)")


def configure_torch() -> None:
    """Sets up torch in a process (or thread) that runs networks: one thread (small batches, and far faster
    on a machine whose cores the other services share), and denormal floats flushed to zero. Without the
    flush, a trained network's tiny weights and optimiser moments make CPU arithmetic several times slower:
    a CartPole learner went from 45 to 6.5 steps/s over 2,400 steps (38.5 with the flush)."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)


def make_model(spec: EnvSpec, config: Config, *, needs: frozenset[str] = frozenset(),
               seed: int | None = None) -> torch.nn.Module:
    """Returns a new network for the environment with the capabilities its algorithm `needs`
    (`zenzero.models.capabilities`; the algorithm's entry in `zenzero.algorithms` says which), its weights
    initialised from `seed` when given. Raises ConfigError when the network cannot take this environment."""
    cls = network_class(config.algorithm.network)
    if seed is not None:
        torch.manual_seed(seed)
    try:
        net = cls(spec, config.algorithm, needs)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if config.algorithm.zero_init_heads:
        zero_last_layers(net)
    return net


def make_inference_model(spec: EnvSpec, config: Config, *, needs: frozenset[str] = frozenset()) -> InferenceModel:
    """Returns a new network wrapped for search (what collectors, the evaluator and reanalyzers act with)."""
    return InferenceModel(make_model(spec, config, needs=needs))
