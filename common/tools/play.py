"""`zenzero play CHECKPOINT`: a person plays a board game against a saved agent in the terminal.

The board is drawn before every move; the person types moves in the game's notation (`b2`, a column number
in Connect Four, `pass` in Go), `quit` to stop; a move that names no cell, or a cell that is not free, is
refused with a message and asked again. The agent searches as the evaluator does and shows its value (its
expected outcome, -1 to 1, from its own side).
"""

from __future__ import annotations

import numpy as np

from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import make_env
from zenzero.games.spiel import MARKS
from zenzero.tools.eval import EvalError, evaluation_agent, load_for_eval


def main(args) -> int:
    """`zenzero play`: returns 0 after a game (or quit), 2 for bad input."""
    import sys

    try:
        return _play(args, input_fn=input)
    except EvalError as exc:
        print(f"zenzero play: {exc}", file=sys.stderr)
        return 2
    except (EOFError, KeyboardInterrupt):
        print("\nbye")
        return 0


def _play(args, input_fn) -> int:
    from pathlib import Path

    from zenzero.models.registry import configure_torch

    config_path, config, spec, model = load_for_eval(Path(args.checkpoint), args.config, args.overrides)
    if spec.num_players != 2:
        raise EvalError(f"{config_path}: env.id {config.env.id!r} is not a board game (games are played against, "
                        "environments are evaluated with zenzero eval)")
    configure_torch()
    agent, simulations = evaluation_agent(config, spec, model, args.seed, args.simulations)
    person = 0 if args.side == "first" else 1
    batch = EnvBatch([make_env(config.env, training=False)], [args.seed], auto_reset=False)
    game = batch.envs[0].game()
    print(f"{config.env.id}: you are {MARKS[person]} ({args.side}), the agent {MARKS[1 - person]} "
          f"({simulations} simulations, learner step {model.learner_step}); type a move, or quit")
    while not game.is_terminal():
        print(game.render())
        if game.to_play() == person:
            action = _ask(game, input_fn)
            if action is None:
                print("bye")
                return 0
            print(f"you play {game.action_name(action)}")
        else:
            decision = agent.act(batch.observe(), temperature=None)
            action = int(decision.actions[0])
            print(f"agent plays {game.action_name(action)} (its value {decision.root_values[0]:+.2f})")
        batch.step(np.array([action]))
        game = batch.envs[0].game()
    print(game.render())
    print({1.0: "you win", 0.0: "draw", -1.0: "the agent wins"}[game.outcome(person)])
    return 0


def _ask(game, input_fn) -> int | None:
    """Returns the legal move the person types (None for quit); refuses others with a message."""
    legal = game.legal_mask()
    while True:
        text = input_fn(f"your move ({MARKS[game.to_play()]}): ").strip()
        if text.lower() in ("quit", "exit", "q"):
            return None
        try:
            action = game.parse_action(text)
        except ValueError as exc:
            print(f"not a move: {exc}")
            continue
        if not legal[action]:
            print(f"illegal move: {game.action_name(action)} is not free")
            continue
        return action
