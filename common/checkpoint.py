"""Checkpoint files (torch): written atomically, read without running code from them."""

from __future__ import annotations

import os
from pathlib import Path

import torch


def save_checkpoint(state: dict, path: Path) -> None:
    """Writes a torch checkpoint so that a crash mid-write leaves the previous file intact."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


def read_checkpoint(path: Path):
    """Returns what a torch checkpoint holds (tensors and plain values only); raises ValueError saying why
    it cannot be read."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several unrelated types for a damaged or foreign file
        first_line = (str(exc).splitlines() or [""])[0][:160]
        raise ValueError(f"not a torch checkpoint file (torch.load with weights_only=True failed: "
                         f"{type(exc).__name__}: {first_line})") from None
