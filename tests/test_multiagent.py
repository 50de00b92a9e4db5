"""Many agents (zenzero.envs.multiagent): the PettingZoo adapter, one row, search and segment per agent, agents
that join and leave, per-agent and per-team returns, the baselines, and the MPE worlds end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import short_launch

from zenzero.acting.baselines import ScriptedAgent, make_baseline
from zenzero.acting.evaluation import Recorder, evaluate, return_metrics
from zenzero.acting.segments import SegmentBuilder, final_values
from zenzero.algorithms import make_agent
from zenzero.cli import check_run_config as check_config
from zenzero.config import ConfigError, EnvConfig, load_config
from zenzero.envs.base import EnvError
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import env_spec, make_env
from zenzero.envs.multiagent import PettingZooEnv, team_of
from zenzero.models.registry import configure_torch, make_inference_model
from zenzero.specs import DataSpec
from zenzero.testing.fakes import Arrivals
from zenzero.tools.monitor.snapshot import eval_sides
from zenzero.tools.plot import learning_curves_figure, read_run

ARRIVALS = EnvConfig(id="zenzero.testing.fakes:Arrivals")


def constant(action: int):
    """Returns a ScriptedAgent that always plays `action`."""
    return ScriptedAgent(lambda obs, rng: np.full(len(obs), action, np.int64), np.random.default_rng(0))


def test_the_adapter_pads_observations_and_appends_the_agent_id():
    env = make_env(EnvConfig(id="zenzero.testing.fakes:Arrivals", agent_id=True))
    assert isinstance(env, PettingZooEnv)
    assert env.agent_names == ("scout_0", "scout_1", "guard_0")
    assert env.spec.obs_shape == (3 + 3,) and env.spec.num_actions == 3  # widest observation + 3 ids
    first = env.reset(seed=0)
    assert sorted(first) == [0, 1]
    np.testing.assert_array_equal(first[1].obs, [1, 0, 0, 0, 1, 0])  # [slot, step], padded, id of slot 1
    out = env.step({0: np.int64(1), 1: np.int64(2)})
    assert out.acted[0].reward == 1.0 and out.acted[1].reward == 4.0 and not out.joined
    out = env.step({0: np.int64(0), 1: np.int64(0)})
    np.testing.assert_array_equal(out.joined[2].obs, [2, 2, 1, 0, 0, 1])  # the guard joined at step 2


def test_agents_join_and_leave_and_the_env_resets_when_none_is_left():
    batch = EnvBatch([make_env(ARRIVALS) for _ in range(2)], [0, 1])
    assert len(batch) == 6 and batch.slots == 3
    assert batch.active.tolist() == [0, 1, 3, 4]           # the guards (rows 2 and 5) have not joined
    seen = []
    for _ in range(5):
        rows = batch.active
        seen.append(rows.tolist())
        step = batch.step(np.ones(len(rows), np.int64), rows)
        assert step.env_steps == 2
        if len(seen) == 3:                                 # step 3: scout_0 terminated
            assert step.terminated[step.rows == 0].all() and step.terminated[step.rows == 3].all()
        if len(seen) == 4:                                 # step 4: the guard left without a flag
            assert step.terminated[step.rows == 2].all() and not step.truncated[step.rows == 2].any()
        if len(seen) == 5:                                 # step 5: scout_1 truncated, the episode ends
            assert step.truncated[step.rows == 1].all() and not step.terminated[step.rows == 1].any()
            assert step.returns == [10.0, 10.0]            # scout_1: 5 steps of action 1 * (slot 1 + 1)
    assert seen == [[0, 1, 3, 4], [0, 1, 3, 4], [0, 1, 2, 3, 4, 5], [1, 2, 4, 5], [1, 4]]
    assert batch.active.tolist() == [0, 1, 3, 4]           # reset: a new episode of both envs


def test_a_step_needs_every_live_agent_of_an_env():
    batch = EnvBatch([make_env(ARRIVALS)], [0])
    with pytest.raises(EnvError, match="an action for each of its live rows"):
        batch.step(np.zeros(1, np.int64), np.array([0]))
    with pytest.raises(EnvError, match="no agent acts there"):
        batch.step(np.zeros(3, np.int64), np.array([0, 1, 2]))  # the guard has not joined


def test_bad_outputs_of_a_multi_agent_env_are_errors_that_name_it():
    env = make_env(EnvConfig(id="zenzero.testing.fakes:Arrivals", kwargs={"nan_at": 1}))
    env.reset()
    with pytest.raises(EnvError, match="agent 'scout_0': observation with NaN"):
        env.step({0: np.int64(0), 1: np.int64(0)})

    class Stranger(Arrivals):
        def step(self, actions):
            out = super().step(actions)
            self.agents.append("stranger")
            return out

    env = PettingZooEnv(Stranger(), "arrivals")
    env.reset()
    with pytest.raises(EnvError, match=r"agents \['stranger'\] are not among possible_agents"):
        env.step({0: np.int64(0), 1: np.int64(0)})
    with pytest.raises(EnvError, match="step raised KeyError"):  # the env's own error, named
        env.step({0: np.int64(0), 1: np.int64(0)})


def test_agents_with_different_action_spaces_are_refused():
    import gymnasium as gym

    world = Arrivals()
    world.action_space = lambda agent: gym.spaces.Discrete(5 if agent == "guard_0" else 3)
    with pytest.raises(EnvError, match="action spaces differ"):
        PettingZooEnv(world, "arrivals")


def test_one_segment_per_agent_with_its_rewards_and_how_it_ended():
    spec = DataSpec(make_env(ARRIVALS).spec, 3)
    batch = EnvBatch([make_env(ARRIVALS)], [0])
    builder = SegmentBuilder("c", spec, len(batch), segment_length=50, tail=3)
    agent, segments = constant(2), []
    for _ in range(5):
        rows = batch.active
        observed = batch.observe(rows)
        decision = agent.act(observed)
        step = batch.step(decision.actions, rows)
        values = None if not step.truncated.any() else np.full(len(rows), 0.5)
        segments += builder.add(observed, decision, step, 0, values)
    by_slot = {int(s.obs[0, 0]): s for s in segments}       # the first observation holds the slot
    assert len(segments) == 3 and sorted(by_slot) == [0, 1, 2]
    scout_0, scout_1, guard = by_slot[0], by_slot[1], by_slot[2]
    np.testing.assert_array_equal(scout_0.rewards, [2, 2, 2])       # 3 steps of action 2 * 1, terminated
    assert scout_0.terminated and scout_0.root_values[-1] == 0
    np.testing.assert_array_equal(scout_1.rewards, [4] * 5)         # truncated: bootstraps from its value
    assert not scout_1.terminated and scout_1.root_values[-1] == 0.5
    np.testing.assert_array_equal(guard.rewards, [6, 6])            # joined at step 2, left at step 4
    assert guard.terminated
    np.testing.assert_array_equal(guard.obs[:, 1], [2, 3, 4])       # its steps, then its last observation


def test_all_agents_of_all_envs_are_searched_in_one_call():
    configure_torch()
    config = load_config(None, ["env.id=zenzero.testing.fakes:Arrivals", "algorithm.num_simulations=4",
                                "algorithm.hidden_size=16", "algorithm.latent_size=8"])
    spec = env_spec(config.env)
    model = make_inference_model(spec, config)
    calls = []
    initial = model.initial
    model.initial = lambda obs: calls.append(len(obs)) or initial(obs)
    agent = make_agent(model, config, spec.action, np.random.default_rng(0))
    batch = EnvBatch([make_env(ARRIVALS) for _ in range(3)], [0, 1, 2])
    for _ in range(5):
        rows = batch.active
        step = batch.step(agent.act(batch.observe(rows), temperature=1.0).actions, rows)
        final_values(agent, step)  # searches the truncated rows at the last step: one more call
    assert calls == [6, 6, 9, 6, 3, 3]


def test_evaluation_reports_each_agent_and_each_team():
    progress = []
    played = evaluate(ARRIVALS, constant(1), episodes=2, seed=0, progress=lambda *counts: progress.append(counts))
    assert progress and set(progress) == {(0, 2)}  # (episodes finished, of): the two play out together
    assert played.agent_names == ("scout_0", "scout_1", "guard_0")
    np.testing.assert_array_equal(played.per_agent, [[3, 10, 6], [3, 10, 6]])
    assert played.totals == [19.0, 19.0]
    metrics = return_metrics(played)
    assert metrics["eval_return_mean"] == 19.0
    assert metrics["eval_agent_return_guard_0"] == 6.0
    assert metrics["eval_team_return_scout"] == 13.0 and metrics["eval_team_return_guard"] == 6.0
    assert team_of("adversary_12") == "adversary" and team_of("agent") == "agent"


def test_one_team_can_play_against_a_baseline():
    played = evaluate(ARRIVALS, constant(1), episodes=1, seed=0, team="guard", opponent=constant(0))
    np.testing.assert_array_equal(played.per_agent, [[0, 0, 6]])  # only the guard played action 1


def test_an_episode_of_many_agents_is_recorded_with_their_summed_return():
    totals = []
    recorder = Recorder(make_env(ARRIVALS), lambda env, step, total: totals.append(total) or np.zeros((2, 2, 3)))
    played = evaluate(ARRIVALS, constant(1), episodes=1, seed=0, first_env=recorder)
    assert len(recorder.frames) == 6 and totals[-1] == played.totals[0] == 19.0  # reset + 5 steps


def test_a_slot_that_no_agent_took_is_not_counted():
    played = evaluate(EnvConfig(id="zenzero.testing.fakes:Arrivals", kwargs={"join_at": 99}), constant(1), 1, 0)
    assert np.isnan(played.per_agent[0, 2]) and played.totals == [13.0]
    assert "eval_agent_return_guard_0" not in return_metrics(played)


def test_on_simple_spread_the_heuristic_beats_random_by_far():
    config = EnvConfig(id="mpe2.simple_spread_v4", kwargs={"N": 3, "max_cycles": 25})
    spec = env_spec(config)
    assert spec.obs_shape == (18,) and spec.num_actions == 5
    returns = {name: np.mean(evaluate(config, make_baseline(name, spec.action, config.kwargs,
                                                            np.random.default_rng(0)), 20, 10_000).totals)
               for name in ("random", "spread_heuristic")}
    assert returns["spread_heuristic"] > returns["random"] + 20  # measured: -44.7 against -78.2


def test_simple_tag_pads_the_good_agent_and_tells_the_roles_apart():
    env = make_env(EnvConfig(id="mpe2.simple_tag_v4", agent_id=True))
    assert env.agent_names == ("adversary_0", "adversary_1", "adversary_2", "agent_0")
    assert env.spec.obs_shape == (16 + 4,)
    first = env.reset(seed=0)
    assert (first[3].obs[14:16] == 0).all() and first[3].obs[16 + 3] == 1  # padded 14 -> 16, then its id


def test_baselines_are_checked_with_the_config():
    with pytest.raises(ConfigError, match="unknown baseline 'clever'"):
        check_config(load_config("configs/mpe/simple_spread_muzero.yaml", ["evaluator.baselines=[random, clever]"]))
    with pytest.raises(ConfigError, match="spread_heuristic plays MPE's 5 discrete moves"):
        check_config(load_config("configs/lunarlander_continuous_sampled_efficientzero.yaml",
                                 ["evaluator.baselines=[spread_heuristic]"]))
    with pytest.raises(ConfigError, match="board games"):
        check_config(load_config("configs/tictactoe_alphazero.yaml", ["evaluator.baselines=[random]"]))


def last_evaluator_record(run_dir) -> dict:
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [r for r in records if r["service"] == "evaluator" and "eval_return_mean" in r][-1]


@pytest.mark.parametrize("config", ["configs/mpe/simple_spread_muzero.yaml",
                                    "configs/mpe/simple_tag_efficientzero.yaml"])
def test_an_mpe_world_trains_end_to_end(tmp_path, config):
    """Collectors search every agent of their envs together and send one segment per agent; the evaluator
    reports each agent's (and each team's) return beside the baselines'."""
    run_dir = short_launch(tmp_path, config, "learner.max_steps=30", "learner.publish_interval=15",
                           "arranger.min_size=300", "algorithm.num_simulations=6", "collector.num_envs=2",
                           "run.collectors=1")
    record = last_evaluator_record(run_dir)
    agents = [k for k in record if k.startswith("eval_agent_return_")]
    curves = read_run(run_dir)
    figure = learning_curves_figure([run_dir])
    assert len(figure.axes) == 3  # the return of each side between the return and the loss
    if "spread" in config:
        assert len(agents) == 3 and "baseline_spread_heuristic_return_mean" in record
        assert record["baseline_random_return_mean"] < record["baseline_spread_heuristic_return_mean"]
        assert sorted(curves.sides) == ["agent_0", "agent_1", "agent_2"]  # one team: each agent
        assert sorted(curves.baselines) == ["random", "spread_heuristic"]  # one team: no team lines
        assert [name for name, _ in eval_sides(record)] == ["agent_0", "agent_1", "agent_2"]
    else:
        assert len(agents) == 4
        assert {"eval_team_return_adversary", "eval_team_return_agent"} <= record.keys()
        assert sorted(curves.sides) == ["adversary", "adversary vs random", "agent", "agent vs random"]
        assert curves.baselines.keys() == {"random", "random: adversary", "random: agent"}
        assert dict(eval_sides(record)) == {"adversary": record["eval_team_return_adversary"],
                                            "agent": record["eval_team_return_agent"]}


def test_evaluation_plays_its_episodes_in_rounds_of_num_envs_in_seed_order(monkeypatch):
    import zenzero.acting.evaluation as evaluation

    cartpole = EnvConfig(id="CartPole-v1")  # a constant push: each seed's start decides when the pole falls
    together = evaluate(cartpole, constant(0), episodes=5, seed=3)
    assert len(set(together.totals)) > 1  # the seeds' returns differ, so their order is visible
    open_now, most_open = [0], [0]

    def counted(*args, **kwargs):  # the real env, its opening and closing counted
        env = make_env(*args, **kwargs)
        close = env.close
        env.close = lambda: open_now.__setitem__(0, open_now[0] - 1) or close()
        open_now[0] += 1
        most_open[0] = max(most_open[0], open_now[0])
        return env

    monkeypatch.setattr(evaluation, "make_env", counted)
    progress = []
    rounds = evaluate(cartpole, constant(0), episodes=5, seed=3, num_envs=2,
                      progress=lambda *counts: progress.append(counts))
    assert rounds.totals == together.totals  # the same seeds, in order
    assert most_open[0] == 2 and open_now[0] == 0  # never more than num_envs at once, all closed
    assert {finished for finished, _ in progress} >= {0, 2, 4} and {of for _, of in progress} == {5}
    with pytest.raises(ValueError, match="num_envs"):
        evaluate(cartpole, constant(0), episodes=1, seed=0, num_envs=0)
