"""MuZero's networks for observations that are tables of entities (`algorithm.network: set`): the
representation is a set encoder, so that one network reads a varying number of entities (GoBigger's
balls, `zenzero.envs.gobigger`) and does not depend on their order; dynamics, prediction, value prefix,
projection heads and Stochastic MuZero's parts are the MLP network's (`zenzero.models.mlp`).

The table convention: observations [E, F] float32, one row per entity, where
- column 0 is 1 for a present row and 0 for a padding row (padding is ignored whatever it holds);
- columns 1..T are a one-hot of the row's type (a present row's type is its largest column there), with
  T = `SetNetwork.row_types`: the GoBigger adapter's `ROW_TYPES` (7: global, own, teammate and opponent
  clones, food, spores, thorns); a table of other types is read by a subclass that sets `row_types`;
- the other F - 1 - T columns are the entity's features.

The encoder: one MLP shared by every row embeds it [B, E, H] (H = `algorithm.hidden_size`); per row type,
the mean and the max of the embeddings of its present rows (zeros for a type with none) [B, T, 2H],
concatenated and through an MLP to the latent [B, latent_size], scaled as the MLP network's
(`algorithm.latent_scale`). The pooling makes the latent the same for any order of the rows of a type and any
padding; keeping the types apart keeps, say, the food from drowning the few opponents.
"""

from __future__ import annotations

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.envs.gobigger import ROW_TYPES
from zenzero.models.mlp import MLPNetwork
from zenzero.models.parts import mlp
from zenzero.specs import EnvSpec


class SetEncoder(nn.Module):
    """Tables [B, E, F] (or flattened [B, E * F]) -> [B, latent] (see the module's doc). The number of rows E
    is read from each input: the weights do not depend on it."""

    def __init__(self, features: int, row_types: int, hidden: int, latent: int):
        super().__init__()
        self.features, self.row_types = features, row_types
        self.embed = mlp([features, hidden, hidden])
        self.head = mlp([2 * row_types * hidden, hidden, latent])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        table = x.reshape(x.shape[0], -1, self.features)                       # [B, E, F]
        types = self.row_types
        present = table[..., 0] > 0.5
        # each row's bucket: its type, or `types` (a bucket dropped below) for padding
        bucket = torch.where(present, table[..., 1:1 + types].argmax(-1), types)  # [B, E]
        rows = self.embed(table)                                                # [B, E, H]
        batch, hidden = rows.shape[0], rows.shape[-1]
        index = bucket.unsqueeze(-1).expand_as(rows)
        total = rows.new_zeros(batch, types + 1, hidden).scatter_add(1, index, rows)
        count = rows.new_zeros(batch, types + 1).scatter_add(1, bucket, torch.ones_like(rows[..., 0]))
        mean = total[:, :types] / count[:, :types, None].clamp(min=1.0)
        # include_self False: a bucket no row reaches keeps its zeros
        peak = rows.new_zeros(batch, types + 1, hidden).scatter_reduce(1, index, rows, "amax", include_self=False)
        return self.head(torch.cat([mean, peak[:, :types]], dim=-1).flatten(1))


class SetNetwork(MLPNetwork):
    """Implements `zenzero.models.protocol.Network` for entity tables [E, F] (see the module's doc)."""

    row_types: int = len(ROW_TYPES)

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig, needs: frozenset[str] = frozenset()):
        if len(spec.obs_shape) != 2:
            raise ValueError(f"algorithm.network 'set': needs observations [E, F], a table of entities (one row "
                             f"each: a present flag, a one-hot of {self.row_types} row types, features), got shape "
                             f"{spec.obs_shape}")
        if spec.obs_shape[1] < 2 + self.row_types:
            raise ValueError(f"algorithm.network 'set': a table row needs a present flag, a one-hot of "
                             f"{self.row_types} row types and at least one feature ({2 + self.row_types} columns), "
                             f"got {spec.obs_shape[1]}")
        if spec.obs_dtype != "float32":
            raise ValueError(f"algorithm.network 'set': needs float32 tables, got {spec.obs_dtype} observations")
        if algo.normalize_obs:
            raise ValueError("algorithm.normalize_obs: the set network reads the present flags and type one-hots "
                             "as they are; scale the features in the environment instead")
        super().__init__(spec, algo, needs)
        # replaces the MLP's representation; it reads the flat observations of MLPNetwork._inputs as tables
        self.representation = SetEncoder(spec.obs_shape[1], self.row_types, algo.hidden_size, algo.latent_size)
