"""`zenzero gtp CHECKPOINT`: the agent as a Go engine speaking the Go Text Protocol (version 2) on stdin and
stdout, so that Go programs and GUIs can play it (`bench/probes/gnugo_match.py` plays it against GNU Go).

Commands: protocol_version, name, version, known_command, list_commands, boardsize (only the board size the
network was trained for), clear_board, komi, play, genmove, showboard, final_score (area scoring, as the
rules), quit. A move for the colour that is not to move is preceded by a pass of the other colour (GTP
lets a controller play one colour twice; the rules here alternate). The agent never resigns.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import TextIO

import numpy as np

from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import make_env
from zenzero.tools.eval import EvalError, evaluation_agent, load_for_eval

COMMANDS = ("protocol_version", "name", "version", "known_command", "list_commands", "boardsize", "clear_board",
            "komi", "play", "genmove", "showboard", "final_score", "quit")
COLOURS = {"b": 0, "black": 0, "w": 1, "white": 1}


class GtpError(ValueError):
    """A command that fails: its message is the GTP error answer."""


class GtpEngine:
    """The agent on one Go board, driven by GTP commands (`handle`)."""

    def __init__(self, env_config, agent):
        self.env_config, self.agent = env_config, agent
        self.board_size = int(env_config.kwargs.get("board_size", 9))
        self.komi = float(env_config.kwargs.get("komi", 7.5))
        self.quit = False
        self._new_game()

    def _new_game(self, moves: tuple[int, ...] = ()) -> None:
        env_config = dataclasses.replace(self.env_config, kwargs={**self.env_config.kwargs, "komi": self.komi})
        self.batch = EnvBatch([make_env(env_config, training=False)], [0], auto_reset=False)
        for move in moves:
            self.batch.step(np.array([move]))

    @property
    def game(self):
        return self.batch.envs[0].game()

    def _play(self, colour: str, action: int | None) -> None:
        """Plays `action` for `colour` (a pass of the other colour first if it is not to move); None plays
        only that pass. Checks every move on a copy first, so that a refused command changes nothing."""
        player = COLOURS.get(colour.lower())
        if player is None:
            raise GtpError(f"invalid color {colour!r}")
        moves = [self.game.pass_action] if player != self.game.to_play() else []
        moves += [] if action is None else [action]
        probe = self.game.clone()
        for move in moves:
            if probe.is_terminal():
                raise GtpError("the game is over (two passes)")
            if not probe.legal_mask()[move]:
                raise GtpError(f"illegal move {probe.action_name(move).upper()}")
            probe.step(move)
        for move in moves:
            self.batch.step(np.array([move]))

    def handle(self, line: str) -> str:
        """Returns the GTP answer to one command line ('=...' or '?...', without the blank line)."""
        words = line.split("#")[0].split()
        ident = words.pop(0) if words and words[0].isdigit() else ""
        if not words:
            return ""
        try:
            return f"={ident} {self._command(words[0].lower(), words[1:])}".rstrip()
        except GtpError as exc:
            return f"?{ident} {exc}"

    def _command(self, name: str, args: list[str]) -> str:
        if name == "protocol_version":
            return "2"
        if name == "name":
            return "zenzero"
        if name == "version":
            from importlib.metadata import version

            return version("zenzero")
        if name == "known_command":
            return "true" if args and args[0] in COMMANDS else "false"
        if name == "list_commands":
            return "\n".join(COMMANDS)
        if name == "quit":
            self.quit = True
            return ""
        if name == "boardsize":
            if not args or args[0] != str(self.board_size):
                raise GtpError(f"unacceptable size (the network plays {self.board_size}x{self.board_size})")
            self._new_game()
            return ""
        if name == "clear_board":
            self._new_game()
            return ""
        if name == "komi":
            try:
                self.komi = float(args[0])
            except (IndexError, ValueError):
                raise GtpError("syntax error (komi FLOAT)") from None
            self._new_game(self.game.moves)
            return ""
        if name == "play":
            if len(args) != 2:
                raise GtpError("syntax error (play COLOR VERTEX)")
            try:
                action = self.game.parse_action(args[1])
            except ValueError:
                raise GtpError(f"invalid vertex {args[1]!r}") from None
            self._play(args[0], action)
            return ""
        if name == "genmove":
            if len(args) != 1:
                raise GtpError("syntax error (genmove COLOR)")
            if self.game.is_terminal():
                return "pass"
            self._play(args[0], None)
            if self.game.is_terminal():  # that pass ended the game
                return "pass"
            action = int(self.agent.act(self.batch.observe(), temperature=None).actions[0])
            self._play(args[0], action)
            return self.game.action_name(action).upper()
        if name == "showboard":
            return "\n" + self.game.render()
        if name == "final_score":
            score = self.game.area_score()
            return "0" if score == 0 else f"{'B' if score > 0 else 'W'}+{abs(score):g}"
        raise GtpError("unknown command")


def serve(engine: GtpEngine, stdin: TextIO, stdout: TextIO) -> None:
    """Answers GTP commands from stdin until quit or end of input."""
    for line in stdin:
        answer = engine.handle(line)
        if answer:
            stdout.write(answer + "\n\n")
            stdout.flush()
        if engine.quit:
            break


def main(args) -> int:
    """`zenzero gtp`: returns 0 after quit or end of input, 2 for a checkpoint that cannot play Go."""
    from pathlib import Path

    from zenzero.models.registry import configure_torch

    try:
        config_path, config, spec, model = load_for_eval(Path(args.checkpoint), args.config, args.overrides)
        if config.env.id != "go":
            raise EvalError(f"{config_path}: env.id is {config.env.id!r}; GTP plays Go")
    except EvalError as exc:
        print(f"zenzero gtp: {exc}", file=sys.stderr)
        return 2
    configure_torch()
    agent, simulations = evaluation_agent(config, spec, model, args.seed, args.simulations)
    serve(GtpEngine(config.env, agent), sys.stdin, sys.stdout)
    return 0
