"""The learner's optimiser and learning-rate schedule, from `learner.*` (the papers' choices as options).

- `adam` with coupled L2 (`weight_decay` added to the gradient): LightZero's choice for its control and
  board configs (0.003, 1e-4);
- `adamw` with decoupled weight decay (Loshchilov and Hutter): UniZero's;
- `sgd` with momentum and coupled L2: the MuZero paper's (momentum 0.9, L2 1e-4, 0.05 decayed by 0.1 every
  350,000 steps, exponentially) and EfficientZero's (0.2, warmed up over 1,000 steps, then 0.1 of it from
  100,000 steps on, in one step).

The rate is a pure function of the learner step (`learning_rate_at`), set on the optimiser before every
step: a resumed learner continues the schedule from its checkpoint's step with nothing else to restore.
"""

from __future__ import annotations

import math

import torch

from zenzero.config import LearnerConfig


def make_optimizer(parameters, config: LearnerConfig) -> torch.optim.Optimizer:
    """Returns the optimiser `learner.optimizer` names over `parameters`, at the schedule's first rate."""
    lr = learning_rate_at(0, config)
    if config.optimizer == "sgd":
        return torch.optim.SGD(parameters, lr=lr, momentum=config.momentum, weight_decay=config.weight_decay)
    if config.optimizer == "adamw":
        return torch.optim.AdamW(parameters, lr=lr, weight_decay=config.weight_decay)
    return torch.optim.Adam(parameters, lr=lr, weight_decay=config.weight_decay)


def learning_rate_at(step: int, config: LearnerConfig) -> float:
    """Returns the learning rate of learner step `step` (0 for the first): a linear warm-up over
    `warmup_steps`, then `lr_schedule` counted from the warm-up's end:
    constant      learning_rate
    exponential   learning_rate * lr_decay_rate ** (t / lr_decay_steps)          (MuZero)
    step          learning_rate * lr_decay_rate ** floor(t / lr_decay_steps)     (EfficientZero)
    cosine        learning_rate * (1 + cos(pi * min(t / lr_decay_steps, 1))) / 2
    """
    base = config.learning_rate
    if step < config.warmup_steps:
        return base * (step + 1) / config.warmup_steps
    t = step - config.warmup_steps
    if config.lr_schedule == "exponential":
        return base * config.lr_decay_rate ** (t / config.lr_decay_steps)
    if config.lr_schedule == "step":
        return base * config.lr_decay_rate ** (t // config.lr_decay_steps)
    if config.lr_schedule == "cosine":
        return base * 0.5 * (1.0 + math.cos(math.pi * min(t / config.lr_decay_steps, 1.0)))
    return base


def set_learning_rate(optimizer: torch.optim.Optimizer, lr: float) -> None:
    """Sets the learning rate of every parameter group."""
    for group in optimizer.param_groups:
        group["lr"] = lr
