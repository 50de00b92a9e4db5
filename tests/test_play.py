"""`zenzero play` driven through a pseudo-terminal, as a person at a terminal would use it."""

import os
import pty
import re
import select
import shutil
import subprocess
import sys
import time

import torch
import yaml

from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.games import TicTacToe
from zenzero.models.registry import make_model

CONFIG = "configs/tictactoe_alphazero.yaml"


class Terminal:
    """A process on a pseudo-terminal; `expect` reads its output until a pattern shows after the last match."""

    def __init__(self, args: list[str]):
        self.master, slave = pty.openpty()
        self.proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
        os.close(slave)
        self.output = ""
        self.pos = 0  # where the last match ended

    def expect(self, pattern: str, timeout: float = 60.0) -> re.Match:
        deadline = time.monotonic() + timeout
        while True:
            match = re.compile(pattern).search(self.output, self.pos)
            if match:
                self.pos = match.end()
                return match
            remaining = deadline - time.monotonic()
            assert remaining > 0, f"no {pattern!r} in the output:\n{self.output[-2000:]}"
            ready, _, _ = select.select([self.master], [], [], remaining)
            if ready:
                try:
                    self.output += os.read(self.master, 4096).decode(errors="replace")
                except OSError:  # the process closed the terminal
                    assert re.compile(pattern).search(self.output, self.pos), self.output[-2000:]

    def send(self, line: str) -> None:
        os.write(self.master, (line + "\n").encode())


def test_a_person_plays_a_whole_game_move_by_move(tmp_path):
    config = load_config(CONFIG)
    net = make_model(env_spec(config.env), config, seed=0)
    torch.save({"net": net.state_dict(), "version": 3, "step": 30}, tmp_path / "weights_final.pt")
    shutil.copy(CONFIG, tmp_path / "config.yaml")
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["env"]["id"] == "tictactoe"
    term = Terminal([sys.executable, "-m", "zenzero.cli", "play", str(tmp_path / "weights_final.pt"),
                     "--simulations", "8"])
    try:
        term.expect(r"you are X \(first\).*learner step 30")
        mirror = TicTacToe()  # the test's own copy of the game, to type legal moves
        term.expect(r"your move \(X\): ")
        term.send("z9")
        term.expect(r"not a move: 'z9' is not a move of TicTacToe")
        refused_taken = False
        while True:
            prompt_or_end = term.expect(r"your move \(X\): |you win|draw|the agent wins")
            if not prompt_or_end.group(0).startswith("your move"):
                break
            if mirror.moves and not refused_taken:  # type a taken cell once
                term.send(mirror.action_name(mirror.moves[0]))
                term.expect(r"illegal move: \w+ is not free")
                term.expect(r"your move \(X\): ")
                refused_taken = True
            move = next(a for a in range(9) if mirror.legal_mask()[a])
            term.send(mirror.action_name(move))
            term.expect(rf"you play {mirror.action_name(move)}")
            mirror.step(move)
            if mirror.is_terminal():
                continue
            reply = term.expect(r"agent plays (\w+) \(its value [+-]\d\.\d\d\)")
            mirror.step(mirror.parse_action(reply.group(1)))
        assert refused_taken and mirror.is_terminal()
        outcome = mirror.terminal_value() if mirror.to_play() == 0 else -mirror.terminal_value()
        assert prompt_or_end.group(0) == {1.0: "you win", 0.0: "draw", -1.0: "the agent wins"}[outcome]
        assert term.proc.wait(timeout=30) == 0
    finally:
        if term.proc.poll() is None:
            term.proc.kill()
        os.close(term.master)
