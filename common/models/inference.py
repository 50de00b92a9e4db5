"""Any `Network` as a `Model` for search: numpy in, numpy out, no gradients, scalar values and rewards."""

from __future__ import annotations

import numpy as np
import torch

from zenzero.models.params import check_params, load_params
from zenzero.models.protocol import AfterstateOutput, Network, NetworkOutput, RecurrentOutput, RootOutput
from zenzero.models.support import support_to_scalar


def _tensor(array: np.ndarray) -> torch.Tensor:
    """Returns a tensor of the array: uint8 stays uint8 (images), other numbers become float32 or int64. A
    read-only array (a decoded message's) is copied: torch takes no read-only memory."""
    array = np.asarray(array)
    if array.dtype != np.uint8:
        array = array.astype(np.int64 if array.dtype.kind in "iu" else np.float32, copy=False)
    array = np.ascontiguousarray(array)
    return torch.from_numpy(array if array.flags.writeable else array.copy())


class InferenceModel:
    """Implements `zenzero.models.protocol.Model` over a network in eval mode. `version` and
    `learner_step` name the weights it holds (0 until weights are loaded)."""

    def __init__(self, net: Network):
        self.net = net.eval()
        self.version = 0
        self.learner_step = 0

    def _scalars(self, out: NetworkOutput) -> tuple[np.ndarray, np.ndarray]:
        value = support_to_scalar(out.value_logits, self.net.value_support)
        return out.policy_logits.numpy(), value.numpy()

    @torch.no_grad()
    def initial(self, obs: np.ndarray) -> RootOutput:
        out = self.net.initial(_tensor(obs))
        logits, value = self._scalars(out)
        return RootOutput(latent=out.latent.numpy(), policy_logits=logits, value=value)

    @torch.no_grad()
    def recurrent(self, latent: np.ndarray, action: np.ndarray, reset: np.ndarray | None = None) -> RecurrentOutput:
        if reset is None:
            out = self.net.recurrent(_tensor(latent), _tensor(action))
        else:  # a value prefix network: the rows of `reset` start from zero memory
            out = self.net.recurrent(_tensor(latent), _tensor(action), reset=torch.from_numpy(np.asarray(reset, bool)))
        logits, value = self._scalars(out)
        reward = support_to_scalar(out.reward_logits, self.net.reward_support)
        return RecurrentOutput(latent=out.latent.numpy(), reward=reward.numpy(), policy_logits=logits, value=value)

    @torch.no_grad()
    def afterstate(self, latent: np.ndarray, action: np.ndarray) -> AfterstateOutput:
        if not hasattr(self.net, "afterstate"):
            raise TypeError(f"{type(self.net).__name__} has no afterstate step (Stochastic MuZero needs one)")
        out = self.net.afterstate(_tensor(latent), _tensor(action))
        chance_logits, value = self._scalars(out)
        return AfterstateOutput(afterstate=out.latent.numpy(), chance_logits=chance_logits, value=value)

    @torch.no_grad()
    def chance(self, afterstate: np.ndarray, outcome: np.ndarray) -> RecurrentOutput:
        if not hasattr(self.net, "chance"):
            raise TypeError(f"{type(self.net).__name__} has no chance step (Stochastic MuZero needs one)")
        out = self.net.chance(_tensor(afterstate), _tensor(outcome))
        logits, value = self._scalars(out)
        reward = support_to_scalar(out.reward_logits, self.net.reward_support)
        return RecurrentOutput(latent=out.latent.numpy(), reward=reward.numpy(), policy_logits=logits, value=value)

    def check(self, params: dict) -> None:
        """Raises ParamsError if published parameters do not fit this model's network."""
        check_params(self.net, params)

    def load(self, params: dict, version: int, learner_step: int) -> None:
        """Loads published parameters; raises ParamsError if they do not fit."""
        load_params(self.net, params)
        self.version = version
        self.learner_step = learner_step
