"""`zenzero gtp`: the Go Text Protocol engine, driven command by command and as a process on stdin/stdout."""

import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from zenzero.algorithms import make_agent
from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.models.registry import make_inference_model, make_model
from zenzero.tools.gtp import GtpEngine

CONFIG = "configs/go9_alphazero.yaml"


@pytest.fixture(scope="module")
def engine():
    config = load_config(CONFIG, ["algorithm.num_simulations=8"])
    spec = env_spec(config.env)
    agent = make_agent(make_inference_model(spec, config), config, spec.action, np.random.default_rng(0))
    return GtpEngine(config.env, agent)


def test_gtp_answers_the_protocol_commands(engine):
    assert engine.handle("protocol_version") == "= 2"
    assert engine.handle("7 name") == "=7 zenzero"
    assert engine.handle("known_command genmove") == "= true" and engine.handle("known_command undo") == "= false"
    assert "final_score" in engine.handle("list_commands").split()
    assert engine.handle("boardsize 19").startswith("? unacceptable size")
    assert engine.handle("bogus") == "? unknown command"
    assert engine.handle("   # a comment") == ""


def test_gtp_plays_moves_and_refuses_bad_ones_without_changing_the_board(engine):
    assert engine.handle("boardsize 9") == "=" and engine.handle("clear_board") == "="
    assert engine.handle("komi 6.5") == "=" and engine.game.komi == 6.5
    assert engine.handle("play b D4") == "="
    assert engine.handle("play B e5") == "="  # black again: white passes first
    assert engine.game.to_play() == 1 and engine.game.action_name(engine.game.moves[1]) == "pass"
    before = engine.game.moves
    assert engine.handle("play w D4") == "? illegal move D4" and engine.game.moves == before
    assert engine.handle("play b D4") == "? illegal move D4" and engine.game.moves == before  # no pass left behind
    assert engine.handle("play x A1") == "? invalid color 'x'"
    assert engine.handle("play w Z9") == "? invalid vertex 'Z9'"
    answer = engine.handle("genmove w")
    assert answer.startswith("= ") and engine.game.to_play() == 0
    vertex = answer[2:]
    assert vertex == "PASS" or engine.game.stones()[1].sum() == 1
    # area scoring: 2 black stones, 1 white, no territory (every empty point reaches both), komi 6.5
    assert engine.handle("final_score") == ("= W+5.5" if vertex != "PASS" else "= W+4.5")
    assert engine.handle("komi 7.5") == "=" and engine.game.moves[:2] == before[:2]  # the game is kept


def test_gtp_final_score_counts_territory_and_ends_after_two_passes(engine):
    engine.handle("clear_board")
    engine.handle("komi 0.5")
    for i in range(1, 10):  # a black wall on column c and a white wall on column d
        assert engine.handle(f"play b C{i}") == "=" and engine.handle(f"play w D{i}") == "="
    # black: 9 stones + 18 points of a-b; white: 9 stones + 45 points of e-j
    assert engine.handle("final_score") == f"= W+{9 + 45 - 9 - 18 + 0.5:g}"
    assert engine.handle("play b pass") == "=" and engine.handle("play w pass") == "="
    assert engine.game.is_terminal() and engine.handle("genmove b") == "= pass"
    assert engine.handle("play b A1") == "? the game is over (two passes)"


def test_zenzero_gtp_speaks_on_stdin_and_stdout(tmp_path):
    config = load_config(CONFIG)
    net = make_model(env_spec(config.env), config, seed=0)
    torch.save({"net": net.state_dict(), "version": 1, "step": 10}, tmp_path / "weights_final.pt")
    shutil.copy(CONFIG, tmp_path / "config.yaml")
    commands = "protocol_version\nboardsize 9\nclear_board\nkomi 7.5\nplay b E5\ngenmove w\nfinal_score\nquit\n"
    done = subprocess.run([sys.executable, "-m", "zenzero.cli", "gtp", str(tmp_path / "weights_final.pt"),
                           "--simulations", "4"], input=commands, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    answers = done.stdout.split("\n\n")
    assert answers[:5] == ["= 2", "=", "=", "=", "="]
    assert answers[5].startswith("= ") and answers[6].startswith("= ") and answers[7] == "="
    bad = subprocess.run([sys.executable, "-m", "zenzero.cli", "gtp", str(tmp_path / "nothing.pt")],
                         input="", capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no such checkpoint file" in bad.stderr
