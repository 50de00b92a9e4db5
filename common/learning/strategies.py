"""The unrolls and extra loss terms that the entries of the table of algorithms (`zenzero.algorithms`) name.

Each imports the torch code it runs when it is called, so that reading the table (the launcher's checks of a
config, before any service starts) does not import torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zenzero.config import AlgorithmConfig

if TYPE_CHECKING:
    from zenzero.learning.losses import BatchTensors, LossTerm
    from zenzero.models.protocol import Network, NetworkOutput


def learned_unroll(net: Network, data: BatchTensors, algo: AlgorithmConfig) -> list[NetworkOutput]:
    """The unroll of MuZero and its relatives, one dynamics step per action (`losses.unroll`; a value
    prefix's memory restarting every `algorithm.value_prefix_horizon` steps). With no actions (AlphaZero's
    unroll_steps 0) it is the initial step alone."""
    from zenzero.learning.losses import unroll

    return unroll(net, data.obs, data.actions, algo.value_prefix_horizon)


def chance_unroll(net: Network, data: BatchTensors, algo: AlgorithmConfig) -> list[NetworkOutput]:
    """Stochastic MuZero's unroll through afterstates and chance codes (`losses.stochastic_unroll`): the
    learned encoder's codes, or the env's own outcomes with `algorithm.true_chance_codes`."""
    from zenzero.learning.losses import stochastic_unroll

    return stochastic_unroll(net, data.obs, data.actions, data.unroll_obs,
                             data.chance_outcomes if algo.true_chance_codes else None)


def no_terms(algo: AlgorithmConfig) -> list[LossTerm]:
    """The extra terms of an algorithm that has none beyond the common ones."""
    return []


def chance_terms(algo: AlgorithmConfig) -> list[LossTerm]:
    """Stochastic MuZero's terms: the chance prediction, the afterstate value and, with a learned encoder, its
    commitment (`losses.ChanceLoss`, `AfterstateValueLoss`, `CommitmentLoss`)."""
    from zenzero.learning.losses import AfterstateValueLoss, ChanceLoss, CommitmentLoss

    terms = [ChanceLoss(algo.chance_loss_weight), AfterstateValueLoss(algo.value_loss_weight, algo.value_support_size)]
    if not algo.true_chance_codes:
        terms.append(CommitmentLoss(algo.commitment_loss_weight))
    return terms
