"""Which part of a MuZero-shaped network keeps it from learning simple_spread's action values? (issue 14)

Fits a Q function of one agent's 5 moves by squared error to the discounted 10-step returns (of the
difference rewards) of `EPISODES` uniformly random episodes, as `bench/spread_probe.py --regression-episodes`
does, with one of these structures, then plays its greedy agent on the evaluator's 20 episodes (seeds
10,000..10,019; random play scores -78.2, the heuristic -44.7, half the gap -61.5):

    out          observation -> 256 -> 256 -> the 5 moves' Q (the probe's plain Q network)
    in           (observation, one-hot move) -> 256 -> 256 -> Q
    muzero       MuZero's MLP path: representation (256, LayerNorm, 128) -> latent scaled -> with the
                 one-hot move through the dynamics (256, 256, LayerNorm, 128) -> latent scaled -> 256 -> Q
    muzero_nomm  muzero without the min-max scaling of the latents (algorithm.latent_scale: none)
    muzero_noln  muzero without the LayerNorms
    muzero_nomm_lnlat  muzero_nomm with a LayerNorm (no affine) on each latent instead

    python bench/spread_q_structures.py muzero 2000
"""

from __future__ import annotations

import sys

import numpy as np
import torch
import torch.nn.functional as F
from spread_probe import random_returns  # (bench/ is the script's folder)
from torch import nn

from zenzero.acting.baselines import ScriptedAgent
from zenzero.acting.evaluation import evaluate
from zenzero.config import load_config

STRUCTURES = ("out", "in", "muzero", "muzero_nomm", "muzero_noln", "muzero_nomm_lnlat")
HORIZON, STEPS, WIDTH, LATENT = 10, 6000, 256, 128


def q_function(structure: str, obs_size: int):
    """Returns (parameters, q) where q(obs [B, obs_size]) -> [B, 5]."""
    one_hot = [F.one_hot(torch.tensor(k), 5).float() for k in range(5)]
    if structure == "out":
        net = nn.Sequential(nn.Linear(obs_size, WIDTH), nn.ReLU(), nn.Linear(WIDTH, WIDTH), nn.ReLU(),
                            nn.Linear(WIDTH, 5))
        return net.parameters(), net
    if structure == "in":
        net = nn.Sequential(nn.Linear(obs_size + 5, WIDTH), nn.ReLU(), nn.Linear(WIDTH, WIDTH), nn.ReLU(),
                            nn.Linear(WIDTH, 1))
        return net.parameters(), lambda obs: torch.cat(
            [net(torch.cat([obs, move.expand(len(obs), 5)], 1)) for move in one_hot], 1)
    norm = (lambda n: nn.Identity()) if "noln" in structure else nn.LayerNorm
    representation = nn.Sequential(nn.Linear(obs_size, WIDTH), norm(WIDTH), nn.ReLU(), nn.Linear(WIDTH, LATENT))
    dynamics = nn.Sequential(nn.Linear(LATENT + 5, WIDTH), norm(WIDTH), nn.ReLU(), nn.Linear(WIDTH, WIDTH),
                             norm(WIDTH), nn.ReLU(), nn.Linear(WIDTH, LATENT))
    head = nn.Sequential(nn.Linear(LATENT, WIDTH), nn.ReLU(), nn.Linear(WIDTH, 1))
    if "lnlat" in structure:
        representation.append(nn.LayerNorm(LATENT, elementwise_affine=False))
        dynamics.append(nn.LayerNorm(LATENT, elementwise_affine=False))

    def scale(z: torch.Tensor) -> torch.Tensor:
        if "nomm" in structure:
            return z
        low, high = z.min(1, keepdim=True)[0], z.max(1, keepdim=True)[0]
        return (z - low) / (high - low + 1e-5)

    def q(obs: torch.Tensor) -> torch.Tensor:
        latent = scale(representation(obs))
        return torch.cat([head(scale(dynamics(torch.cat([latent, move.expand(len(obs), 5)], 1))))
                          for move in one_hot], 1)

    return nn.ModuleList([representation, dynamics, head]).parameters(), q


def main() -> None:
    structure, episodes = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 2000
    if structure not in STRUCTURES:
        raise SystemExit(f"structure {structure!r}: one of {', '.join(STRUCTURES)}")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    config = load_config("configs/mpe/simple_spread_muzero.yaml")
    x, a, y = random_returns(config, episodes, HORIZON, np.random.default_rng(2))
    parameters, q = q_function(structure, x.shape[1])
    optimizer = torch.optim.Adam(parameters, 1e-3)
    generator = torch.Generator().manual_seed(0)
    for _ in range(STEPS):
        rows = torch.randint(len(x), (256,), generator=generator)
        loss = ((q(x[rows]).gather(1, a[rows, None])[:, 0] - y[rows]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        agent = ScriptedAgent(lambda obs, rng: q(torch.tensor(np.asarray(obs.obs, np.float32))).argmax(1).numpy()
                              .astype(np.int64), np.random.default_rng(0))
        returns = evaluate(config.env, agent, 20, 10_000).totals
    print(f"{structure}, {episodes} random episodes ({len(x)} agent positions), {STEPS} steps: last loss "
          f"{loss.item():.3f}, greedy agent's mean return {np.mean(returns):.1f} over 20 episodes")


if __name__ == "__main__":
    main()
