"""The invertible value transform of MuZero and categorical supports for values and rewards.

h(x) = sign(x) (sqrt(|x| + 1) - 1) + eps x squashes returns; a scalar is represented on the integer
support [-n, n] by two-hot weights on the two bins around h(x), and read back as h^-1 of the
expectation of the predicted distribution. A support of n = 0 is no categorical at all: the head has one
output, the value itself (AlphaZero's; the loss terms then regress it, `zenzero.learning.losses`).
"""

from __future__ import annotations

import torch

EPS = 0.001


def value_transform(x: torch.Tensor) -> torch.Tensor:
    """Returns h(x), elementwise."""
    return torch.sign(x) * (torch.sqrt(torch.abs(x) + 1.0) - 1.0) + EPS * x


def inverse_value_transform(y: torch.Tensor) -> torch.Tensor:
    """Returns h^-1(y), elementwise."""
    root = (torch.sqrt(1.0 + 4.0 * EPS * (torch.abs(y) + 1.0 + EPS)) - 1.0) / (2.0 * EPS)
    return torch.sign(y) * (root * root - 1.0)


def scalar_to_support(x: torch.Tensor, support_size: int) -> torch.Tensor:
    """Returns two-hot weights [..., 2n+1] on the support [-n, n] for h(x), clipped to the support."""
    y = value_transform(x).clamp(-support_size, support_size)
    low = torch.floor(y)
    upper_weight = y - low
    low_index = (low + support_size).long()
    high_index = (low_index + 1).clamp(max=2 * support_size)
    out = torch.zeros(*x.shape, 2 * support_size + 1, dtype=torch.float32, device=x.device)
    out.scatter_add_(-1, low_index.unsqueeze(-1), (1.0 - upper_weight).unsqueeze(-1))
    out.scatter_add_(-1, high_index.unsqueeze(-1), upper_weight.unsqueeze(-1))
    return out


def support_to_scalar(logits: torch.Tensor, support_size: int) -> torch.Tensor:
    """Returns h^-1 of the expected support value of softmax(logits) [..., 2n+1] -> [...] (n = 0: the one
    output itself)."""
    if support_size == 0:
        return logits[..., 0]
    bins = torch.arange(-support_size, support_size + 1, dtype=logits.dtype, device=logits.device)
    expected = (torch.softmax(logits, dim=-1) * bins).sum(-1)
    return inverse_value_transform(expected)
