"""GoBigger (zenzero.envs.gobigger) and the set network (zenzero.models.sets): the entity table's layout,
seeding, the team's reward for each player, the episode's end at the frame limit, malformed GoBigger
outputs, the set encoder's invariance to row order and padding, and T2P2 end to end."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from zenzero.bus.session import free_tcp_endpoint
from zenzero.config import ConfigError, EnvConfig, load_config
from zenzero.envs.base import EnvError
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import make_env
from zenzero.envs.gobigger import FIRST_FEATURE, NUM_ACTIONS, REWARD_SCALE, ROW_TYPES, SCORE_SCALE, GoBiggerEnv
from zenzero.envs.multiagent import team_of
from zenzero.models.registry import make_model
from zenzero.models.sets import SetNetwork
from zenzero.specs import EnvSpec

CONFIG = "configs/gobigger/t2p2_muzero.yaml"
TYPES = len(ROW_TYPES)


def t2p2(**kwargs) -> GoBiggerEnv:
    return make_env(EnvConfig(id="gobigger/st_t2p2", kwargs=kwargs))


def random_actions(rng: np.random.Generator) -> dict[int, np.ndarray]:
    return {slot: np.int64(rng.integers(NUM_ACTIONS)) for slot in range(4)}


def blocks(env: GoBiggerEnv) -> list[slice]:
    """Returns the rows of each kind of ball in the table (own, teammate, opponent clones, food, spores, thorns)."""
    return [slice(int(offset), int(offset) + cap) for offset, cap in zip(env.offsets, env.caps)]


def doctor(env: GoBiggerEnv, change) -> None:
    """Makes the env's GoBigger server return observations that `change(global_state, player_states)` edits."""
    observe = env.server.obs

    def doctored():
        glob, players, info = observe()
        change(glob, players)
        return glob, players, info

    env.server.obs = doctored


def test_the_players_are_slots_by_team_and_see_a_table_of_balls():
    env = t2p2()
    assert isinstance(env, GoBiggerEnv)
    assert env.agent_names == ("team0_0", "team0_1", "team1_0", "team1_1")
    assert [team_of(name) for name in env.agent_names] == ["team0", "team0", "team1", "team1"]
    assert env.spec.obs_shape == (1 + 16 + 16 + 32 + 32 + 16 + 8, 1 + TYPES + 10) and env.spec.obs_dtype == "float32"
    assert env.spec.action.is_discrete and env.spec.num_actions == 27
    first = env.reset(seed=0)
    assert sorted(first) == [0, 1, 2, 3]
    for step in first.values():
        table = step.obs
        assert table.shape == env.spec.obs_shape and np.isfinite(table).all()
        assert step.legal.all()  # 13,000 points a player at the start: it can eject and split
        present = table[:, 0] == 1
        assert set(np.unique(table[:, 0])) <= {0.0, 1.0}
        assert (table[~present] == 0).all()  # padding is zeros
        assert (table[present, 1:FIRST_FEATURE].sum(1) == 1).all()  # one type each
        assert table[0, 1] == 1 and table[0, FIRST_FEATURE] == 1.0  # the global row: all the frames left
        assert table[0, FIRST_FEATURE + 2] == pytest.approx(26_000 / SCORE_SCALE)  # the team's score
        for kind, rows in enumerate(blocks(env), start=1):
            block = table[rows]
            shown = block[:, 0] == 1
            assert (block[shown, 1 + kind] == 1).all(), ROW_TYPES[kind]
            assert (np.diff(shown.astype(int)) <= 0).all()  # present rows first
            distances = block[shown, FIRST_FEATURE + 2]
            assert (np.diff(distances) >= 0).all(), ROW_TYPES[kind]  # the nearest first
        own, food = table[blocks(env)[0]], table[blocks(env)[3]]
        assert own[0, 0] == 1 and own[0, FIRST_FEATURE + 9] == 0.0  # its one clone, its biggest
        assert food[:, 0].all()  # more than 32 food balls in view: the cap is full
    assert first[0].obs.nbytes == 121 * 18 * 4


def test_the_caps_keep_the_nearest_balls():
    full, capped = t2p2(), t2p2(max_food=3, max_opponents=0)
    assert capped.spec.obs_shape == (1 + 16 + 16 + 0 + 3 + 16 + 8, 18)
    table, small = full.reset(seed=1)[0].obs, capped.reset(seed=1)[0].obs
    np.testing.assert_array_equal(small[capped.offsets[3]:capped.offsets[3] + 3],
                                  table[full.offsets[3]:full.offsets[3] + 3])
    with pytest.raises(EnvError, match="env.kwargs.max_food: expected an integer of at least 0, got -1"):
        t2p2(max_food=-1)
    with pytest.raises(EnvError, match="env.kwargs.frame_limit: expected an integer of at least 1, got 0"):
        t2p2(frame_limit=0)


def test_a_seed_fixes_the_whole_episode_and_the_next():
    def play(seed: int) -> list[np.ndarray]:
        env, rng = t2p2(frame_limit=40), np.random.default_rng(0)
        seen = [env.reset(seed=seed)[0].obs]
        for _ in range(25):  # the end of the first episode and into the next
            actions = random_actions(rng)
            actions[1] = np.int64(9 * 2 + 8)  # a split with no direction: along the clones' own ones
            out = env.step(actions)
            seen += [out.acted[slot].obs for slot in range(4)]
            seen.append(np.array([out.acted[slot].reward for slot in range(4)]))
            if out.acted[0].truncated:
                seen.append(env.reset()[3].obs)
        return seen

    first, again, other = play(3), play(3), play(4)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], other[0])


def test_every_player_gets_its_teams_score_change():
    env, rng = t2p2(), np.random.default_rng(0)
    last = env.reset(seed=0)
    rewards = []
    for _ in range(40):
        out = env.step(random_actions(rng))
        step = out.acted
        assert step[0].reward == step[1].reward and step[2].reward == step[3].reward
        for slot in (0, 2):
            team_score = FIRST_FEATURE + 2
            change = (step[slot].obs[0, team_score] - last[slot].obs[0, team_score]) * SCORE_SCALE / REWARD_SCALE
            assert step[slot].reward == pytest.approx(change, abs=1e-2)
        rewards.append(step[0].reward)
        last = step
    assert any(r > 0 for r in rewards)  # some food eaten


def test_the_episode_ends_at_the_frame_limit_with_every_player_truncated():
    batch = EnvBatch([t2p2(frame_limit=21), t2p2(frame_limit=21)], [0, 1], auto_reset=False)
    assert len(batch) == 8 and batch.active.tolist() == list(range(8))
    rng = np.random.default_rng(0)
    for k in range(11):  # 2 frames a step: the 11th step ends at frame 21
        step = batch.step(rng.integers(0, NUM_ACTIONS, 8))
        assert step.env_steps == 2 and not step.terminated.any()
        assert step.truncated.all() == (k == 10) and step.truncated.any() == (k == 10)
    assert len(step.returns) == 8 and len(batch.active) == 0
    returns = batch.episode_returns()
    assert returns.shape == (2, 4) and (returns[:, 0] == returns[:, 1]).all() and (returns[:, 2] == returns[:, 3]).all()
    assert (step.final.obs[:, 0, FIRST_FEATURE] == 0).all()  # no frames left


def test_actions_map_to_a_direction_and_a_kind_and_the_mask_follows_the_player():
    env = t2p2()
    env.reset(seed=0)
    assert env._native(np.int64(2)) == pytest.approx([0.0, 1.0, 0])  # move 2: +y, a plain move
    assert env._native(np.int64(9 + 0)) == [1.0, 0.0, 1]              # move 0: +x, and eject
    assert env._native(np.int64(18 + 8)) == [None, None, 2]           # no direction, split
    with pytest.raises(EnvError, match=r"action 27 outside \[0, 27\)"):
        env.step({slot: np.int64(27) for slot in range(4)})
    with pytest.raises(EnvError, match=r"an action for every player \(slots \[0, 1, 2, 3\]\), got slots \[0, 1\]"):
        env.step({0: np.int64(0), 1: np.int64(0)})

    def tired(glob, players):
        players[0]["can_split"] = False
        players[3]["can_eject"] = False

    doctor(env, tired)
    out = env.step({slot: np.int64(0) for slot in range(4)})
    assert out.acted[0].legal[:18].all() and not out.acted[0].legal[18:].any()
    assert out.acted[3].legal[:9].all() and not out.acted[3].legal[9:18].any() and out.acted[3].legal[18:].all()


@pytest.mark.parametrize("change, message", [
    (lambda g, p: p[0]["overlap"]["clone"][0].__setitem__(2, float("nan")), r"overlap\['clone'\] holds NaN"),
    (lambda g, p: p[1]["overlap"]["food"].append([1.0, 2.0]), r"team0_1 \(GoBigger's 1\): overlap\['food'\] is not"),
    (lambda g, p: p[2].pop("rectangle"), r"team1_0 \(GoBigger's 2\): rectangle None is not a vision window"),
    (lambda g, p: p[3].__setitem__("can_split", 1), "can_split 1 .* not booleans"),
    (lambda g, p: g["leaderboard"].pop(1), r"global_state\['leaderboard'\] .* teams \[0, 1\]"),
    (lambda g, p: g.__setitem__("last_frame_count", -2), r"global_state\['last_frame_count'\] -2"),
    (lambda g, p: p.pop(3), r"player_states has no players \[3\]"),
])
def test_malformed_gobigger_outputs_are_errors_that_name_the_field(change, message):
    env = t2p2()
    env.reset(seed=0)
    doctor(env, change)
    with pytest.raises(EnvError, match=message):
        env.step({slot: np.int64(0) for slot in range(4)})


def test_only_configs_of_the_standard_game_are_made():
    with pytest.raises(EnvError, match="gobigger.configs has no config 'st_t9p9'"):
        make_env(EnvConfig(id="gobigger/st_t9p9"))
    with pytest.raises(EnvError, match=r"the standard game \(st_...\)"):
        make_env(EnvConfig(id="gobigger/sp_t4p3"))
    assert t2p2().render() is None and t2p2().game() is None


def small_set_network(spec: EnvSpec) -> SetNetwork:
    config = load_config(CONFIG, ["algorithm.hidden_size=16", "algorithm.latent_size=8"])
    net = make_model(spec, config, seed=0)
    assert isinstance(net, SetNetwork)
    return net.eval()


def latent(net: SetNetwork, tables: np.ndarray) -> torch.Tensor:
    with torch.no_grad():
        return net.initial(torch.from_numpy(np.asarray(tables, np.float32))).latent


def test_the_set_network_has_the_documented_shapes():
    env = t2p2()
    tables = np.stack([step.obs for step in env.reset(seed=0).values()])
    net = small_set_network(env.spec)
    with torch.no_grad():
        first = net.initial(torch.from_numpy(tables))
        step = net.recurrent(first.latent, torch.arange(4))
    assert tuple(first.latent.shape) == (4, 8) and tuple(first.policy_logits.shape) == (4, 27)
    assert tuple(first.value_logits.shape) == (4, 41)
    assert tuple(step.latent.shape) == (4, 8) and tuple(step.reward_logits.shape) == (4, 21)
    assert float(first.latent.min()) >= 0.0 and float(first.latent.max()) <= 1.0
    config = load_config(CONFIG)
    with pytest.raises(ConfigError, match=r"'set': needs observations \[E, F\].*got shape \(18,\)"):
        make_model(EnvSpec.discrete((18,), 27), config)
    with pytest.raises(ConfigError, match="a one-hot of 7 row types and at least one feature"):
        make_model(EnvSpec.discrete((5, 8), 27), config)


def test_the_latent_depends_neither_on_the_order_of_rows_nor_on_padding():
    env, rng = t2p2(), np.random.default_rng(0)
    table = env.reset(seed=0)[0].obs
    net = small_set_network(env.spec)
    base = latent(net, table[None])
    food = blocks(env)[3]
    shuffled = table.copy()
    shuffled[food] = table[food][rng.permutation(food.stop - food.start)]  # the food rows among themselves
    anywhere = table[rng.permutation(len(table))]                           # every row anywhere
    garbage = table.copy()
    padding = garbage[:, 0] == 0
    garbage[padding, 1:] = rng.normal(size=(int(padding.sum()), table.shape[1] - 1))  # padding holding anything
    longer = np.concatenate([table, np.zeros((10, table.shape[1]), np.float32)])  # 10 more padding rows
    for other in (shuffled, anywhere, garbage):
        torch.testing.assert_close(latent(net, other[None]), base, atol=1e-5, rtol=0)
    torch.testing.assert_close(latent(net, longer[None]), base, atol=1e-5, rtol=0)
    moved = table.copy()
    moved[food.start, FIRST_FEATURE] += 0.5  # the nearest food ball elsewhere
    assert not torch.allclose(latent(net, moved[None]), base, atol=1e-5)


def last_evaluator_record(run_dir) -> dict:
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [r for r in records if r["service"] == "evaluator" and "eval_return_mean" in r][-1]


def test_t2p2_trains_end_to_end(tmp_path):
    """The collector searches the four players of its two envs together and sends one segment per player; the
    evaluator reports each team's return."""
    settings = [f"bus.router={free_tcp_endpoint()}", f"run.runs_dir={tmp_path / 'runs'}", "learner.max_steps=10",
                "learner.batch_size=16", "learner.publish_interval=5", "arranger.min_size=150",
                "evaluator.episodes=1", "evaluator.baselines=[]", "run.max_wall_s=90",
                "algorithm.num_simulations=4", "env.kwargs={frame_limit: 80}"]
    result = subprocess.run([sys.executable, "-m", "zenzero.cli", "launch", CONFIG, *[f"--set={o}" for o in settings]],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "stopping: learner finished" in result.stdout
    record = last_evaluator_record(next(tmp_path.glob("runs/*")))
    assert {"eval_team_return_team0", "eval_team_return_team1"} <= record.keys()
    assert len([k for k in record if k.startswith("eval_agent_return_")]) == 4
