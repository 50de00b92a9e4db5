"""What a network can do beyond the protocol's core, asked before any service starts.

The launcher checks a config against these (`zenzero.cli.check_run_config`): Stochastic MuZero needs a network
with afterstate and chance steps, a value prefix needs a `recurrent` that takes `reset`. For the built-in
networks the answer is the table below, so that the check does not import torch (about 2.5 s and 190 MB on
every launch); any other network (`module:Class`, or one added to `registry.NETWORKS`) is imported and read
from its class. `tests/test_models.py` holds the table to the classes.
"""

from __future__ import annotations

import inspect

from zenzero.models.protocol import AFTERSTATE, VALUE_PREFIX

BUILT_IN: dict[str, frozenset[str]] = {
    "mlp": frozenset({AFTERSTATE, VALUE_PREFIX}),
    "resnet": frozenset({VALUE_PREFIX}),
    "set": frozenset({AFTERSTATE, VALUE_PREFIX}),
}


def capabilities_of(cls: type) -> frozenset[str]:
    """Returns what a network class can do, read from its methods."""
    found = set()
    if hasattr(cls, "afterstate") and hasattr(cls, "chance"):
        found.add(AFTERSTATE)
    if "reset" in inspect.signature(cls.recurrent).parameters:
        found.add(VALUE_PREFIX)
    return frozenset(found)


def built_in_with(capability: str) -> str:
    """Names the built-in networks that can do `capability`, for an error message: 'mlp and set'."""
    names = [name for name, can in BUILT_IN.items() if capability in can]
    if not names:
        return "no built-in network"
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def network_capabilities(name: str) -> frozenset[str]:
    """Returns what the network `algorithm.network` names can do; raises ConfigError if it names none."""
    if name in BUILT_IN:
        return BUILT_IN[name]
    from zenzero.models.registry import network_class

    return capabilities_of(network_class(name))
