"""A network's parameters as plain float32 arrays (what `Weights.params` carries), checked before loading."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class ParamsError(ValueError):
    """Parameters do not fit a network; the message names the first key that does not."""


def export_params(net: nn.Module) -> dict[str, np.ndarray]:
    """Returns the state dict as float32 numpy arrays (buffers such as batch-norm statistics included)."""
    return {name: t.detach().cpu().numpy().astype(np.float32, copy=True) for name, t in net.state_dict().items()}


def check_params(net: nn.Module, params: dict) -> None:
    """Raises ParamsError naming the first key of `params` that does not fit `net`."""
    state = net.state_dict()
    missing = state.keys() - params.keys()
    if missing:
        raise ParamsError(f"params: missing {sorted(missing)[:3]}")
    extra = params.keys() - state.keys()
    if extra:
        raise ParamsError(f"params: unknown {sorted(extra)[:3]}")
    for name, tensor in state.items():
        if tuple(np.shape(params[name])) != tuple(tensor.shape):
            raise ParamsError(f"params[{name}]: expected shape {tuple(tensor.shape)}, got {np.shape(params[name])}")


def load_params(net: nn.Module, params: dict) -> None:
    """Loads `params` (arrays, any float dtype) into `net`; raises ParamsError naming the first key that
    does not fit."""
    check_params(net, params)
    net.load_state_dict({name: torch.from_numpy(np.array(value)) for name, value in params.items()})
