"""How collectors explore, as config switches (`algorithm`): the visit-count temperature on a schedule,
epsilon-greedy over the search's action, and (in the search loops themselves) root Dirichlet noise or
Gumbel noise. The learning side of exploration is in the loss (`EntropyBonus`) and the targets (RND,
`zenzero.learning.rnd`).

- `temperature_schedule(algo)`: [[learner step, temperature], ...], the last pair whose step is reached
  applying; `algorithm.temperature_decay_steps` N gives the paper's, 1 then 0.5 from N/2 and 0.25 from
  3N/4; a single pair is a fixed temperature.
- `unreached_temperatures(config)`: a note for the launcher when the run's env-step budget ends before the
  schedule's later temperatures begin (the schedule counts learner steps; a short budget at the default
  schedule collects at temperature 1 throughout).
- `epsilon_at(algo, env_steps)`: the probability of a random action, falling linearly from 1 to
  `algorithm.epsilon` over a collector's first `epsilon_decay_steps` env steps.
- `epsilon_greedy(...)`: replaces each action with a uniformly random legal one with that probability;
  the search's policy stays the training target (the action taken is what the segment records).
"""

from __future__ import annotations

import numpy as np

from zenzero.config import AlgorithmConfig, Config
from zenzero.specs import ActionSpec


def temperature_schedule(algo: AlgorithmConfig) -> list:
    """Returns the [[learner step, temperature], ...] pairs the config gives."""
    n = algo.temperature_decay_steps
    if n:
        return [[0, 1.0], [n // 2, 0.5], [(3 * n) // 4, 0.25]]
    return algo.temperature_schedule


def temperature_at(schedule: list, step: int) -> float:
    """Returns the visit-count temperature that the schedule gives at a learner step."""
    temperature = schedule[0][1]
    for start, value in schedule:
        if step >= start:
            temperature = value
    return float(temperature)


def unreached_temperatures(config: Config) -> str | None:
    """Returns a note naming the temperatures of the schedule that the run's budget never reaches, or None
    (every one reached, or no budget: run.max_env_steps or arranger.replay_ratio 0). The run's learner steps
    are estimated as the limiter holds them: max_env_steps x replay_ratio / batch_size."""
    env_steps, ratio = config.run.max_env_steps, config.arranger.replay_ratio
    if not env_steps or not ratio:
        return None
    learner_steps = int(env_steps * ratio / config.learner.batch_size)
    schedule = temperature_schedule(config.algorithm)
    unreached = [(int(start), float(t)) for start, t in schedule if start > learner_steps]
    if not unreached:
        return None
    used = list(dict.fromkeys(float(t) for start, t in schedule if start <= learner_steps)) or [float(schedule[0][1])]
    source = ("algorithm.temperature_decay_steps" if config.algorithm.temperature_decay_steps
              else "algorithm.temperature_schedule")
    return (f"{source}: run.max_env_steps {env_steps:,} at arranger.replay_ratio {ratio:g} and learner.batch_size "
            f"{config.learner.batch_size} is about {learner_steps:,} learner steps, so the collectors never reach "
            f"temperature " + " or ".join(f"{t:g} (from learner step {start:,})" for start, t in unreached)
            + f"; they play at {', '.join(f'{t:g}' for t in used)}; set algorithm.temperature_decay_steps="
            f"{learner_steps} for the paper's schedule over this run, or a fixed temperature")


def epsilon_at(algo: AlgorithmConfig, env_steps: int) -> float:
    """Returns the epsilon-greedy probability after `env_steps` env steps of a collector."""
    if not algo.epsilon_decay_steps:
        return algo.epsilon
    done = min(env_steps / algo.epsilon_decay_steps, 1.0)
    return 1.0 + (algo.epsilon - 1.0) * done


def epsilon_greedy(rng: np.random.Generator, actions: np.ndarray, legal: np.ndarray, action: ActionSpec,
                   epsilon: float) -> np.ndarray:
    """Returns `actions` [N, *shape] with each row replaced, with probability `epsilon`, by a uniformly random
    action: a legal one of `legal` [N, A] for discrete actions, any of the space for the others."""
    if epsilon <= 0.0:
        return actions
    chosen = rng.random(len(actions)) < epsilon
    if not chosen.any():
        return actions
    out = actions.copy()
    if action.is_discrete:
        weights = legal[chosen].astype(np.float64)
        cumulative = weights.cumsum(axis=1)
        draws = rng.random(len(weights)) * cumulative[:, -1]
        out[chosen] = (cumulative <= draws[:, None]).sum(axis=1)
    else:
        out[chosen] = action.random(rng, (int(chosen.sum()),)).astype(out.dtype)
    return out
