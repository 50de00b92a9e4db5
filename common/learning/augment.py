"""EfficientZero's image augmentation of a training batch (its paper, section 4.1, after DrQ and SPR).

- `shift`: each image padded by 4 pixels (edge pixels repeated) and cropped back to its size at a random
  offset, the same offset for all its channels (the stacked frames move together);
- `intensity`: each image's pixels scaled by 1 + 0.05 n, n a standard normal clipped to [-2, 2].

The learner augments the batch's observations and, for the consistency loss, the unroll's observations,
each sample independently, so that the representation learns what stays the same under both. Images are
[B, C, H, W] (uint8 frames become floats in [0, 1], as the networks read them).
"""

from __future__ import annotations

import torch

PAD = 4


def augment(images: torch.Tensor, kinds: tuple[str, ...] | list[str], generator: torch.Generator) -> torch.Tensor:
    """Returns images [B, C, H, W] (or [B, K, C, H, W]: every image on its own) with `kinds` applied."""
    if not kinds:
        return images
    shape = images.shape
    x = images.float() / 255.0 if images.dtype == torch.uint8 else images.float()
    x = x.reshape(-1, *shape[-3:])
    if "shift" in kinds:
        x = random_shift(x, generator)
    if "intensity" in kinds:
        x = random_intensity(x, generator)
    return x.reshape(shape)


def random_shift(x: torch.Tensor, generator: torch.Generator, pad: int = PAD) -> torch.Tensor:
    """Returns each image [N, C, H, W] shifted by up to `pad` pixels each way, the edges repeated."""
    n, _, h, w = x.shape
    padded = torch.nn.functional.pad(x, (pad, pad, pad, pad), mode="replicate")
    dy = torch.randint(0, 2 * pad + 1, (n,), generator=generator)
    dx = torch.randint(0, 2 * pad + 1, (n,), generator=generator)
    rows = (dy[:, None] + torch.arange(h)[None, :])[:, None, :, None].expand(-1, x.shape[1], -1, w + 2 * pad)
    cropped = padded.gather(2, rows)
    cols = (dx[:, None] + torch.arange(w)[None, :])[:, None, None, :].expand(-1, x.shape[1], h, -1)
    return cropped.gather(3, cols)


def random_intensity(x: torch.Tensor, generator: torch.Generator, scale: float = 0.05) -> torch.Tensor:
    """Returns each image [N, ...] times 1 + scale * n, n ~ N(0, 1) clipped to [-2, 2]."""
    noise = torch.randn(x.shape[0], generator=generator).clamp(-2.0, 2.0)
    return x * (1.0 + scale * noise).view(-1, *([1] * (x.dim() - 1)))
