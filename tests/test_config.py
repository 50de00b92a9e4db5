import subprocess
import sys

import pytest
from conftest import CARTPOLE

from zenzero.acting.exploration import temperature_at
from zenzero.config import ConfigError, load_config


def test_shipped_cartpole_config_holds_the_paper_defaults():
    config = load_config(CARTPOLE)
    algo = config.algorithm
    assert (algo.discount, algo.unroll_steps, algo.td_steps, algo.num_simulations) == (0.997, 5, 5, 50)
    assert (algo.pb_c_init, algo.pb_c_base, algo.dirichlet_alpha, algo.dirichlet_weight) == (1.25, 19652, 0.3, 0.25)
    assert (config.learner.weight_decay, config.learner.grad_clip) == (1e-4, 10)
    assert config.env.id == "CartPole-v0"


def _write(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("learner:\n  batchsize: 3\n", "learner.batchsize: unknown key"),
    ("learner:\n  batch_size: many\n", "learner.batch_size: expected an integer, got str 'many'"),
    ("learner:\n  batch_size: 0\n", "learner.batch_size: expected a value >= 1, got 0"),
    ("learner:\n  batch_size: true\n", "learner.batch_size: expected an integer"),
    ("algorithm:\n  discount: 1.5\n", "algorithm.discount: expected a value <= 1.0, got 1.5"),
    ("algorithm:\n  dirichlet_alpha: 0\n", "algorithm.dirichlet_alpha: expected a value > 0.0"),
    ("bus:\n  mode: router\n", "bus.mode: expected one of 'client', 'peer', got 'router'"),
    ("collector: 3\n", "collector: expected a mapping, got int 3"),
    ("- a\n- b\n", "expected a mapping at the top level"),
    ("algorithm:\n  temperature_schedule: [[0, 1.0], [0, 0.5]]\n",
     "algorithm.temperature_schedule[1]: steps must increase"),
    ("arranger:\n  capacity: 10\n  min_size: 20\n", "arranger.min_size: 20 is above arranger.capacity"),
    ("learner: [\n", "is not valid YAML"),
    ("base: 3\n", "base: expected the file name of the config this one builds on, got int 3"),
    ("base: nowhere.yaml\n", "cannot read config file"),
    ("base: c.yaml\n", "base: c.yaml leads back to"),
])
def test_bad_config_names_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError) as info:
        load_config(_write(tmp_path, text))
    assert message in str(info.value)


def test_a_config_builds_on_its_base_section_by_section(tmp_path):
    (tmp_path / "base.yaml").write_text("run:\n  name: base\n  collectors: 3\nlearner:\n  batch_size: 64\n")
    (tmp_path / "mid.yaml").write_text("base: base.yaml\nrun:\n  name: mid\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "top.yaml").write_text("base: ../mid.yaml\nlearner:\n  learning_rate: 0.01\n")
    config = load_config(tmp_path / "sub" / "top.yaml", ["learner.batch_size=32"])
    assert (config.run.name, config.run.collectors) == ("mid", 3)  # the nearest file's setting wins
    assert (config.learner.batch_size, config.learner.learning_rate) == (32, 0.01)  # then the overrides


def test_every_shipped_config_loads_with_a_name_of_its_own():
    configs = sorted(CARTPOLE.parent.rglob("*.yaml"))
    assert len(configs) >= 4 + 7 + 18  # CartPole, MinAtar, Atari
    names = [load_config(path).run.name for path in configs]
    assert len(set(names)) == len(names), names


def test_every_shipped_config_makes_its_environment_and_steps_it():
    import dataclasses

    import numpy as np

    from zenzero.envs.batch import EnvBatch
    from zenzero.envs.factory import make_env

    envs = {}
    for path in sorted(CARTPOLE.parent.rglob("*.yaml")):
        env = load_config(path).env
        envs.setdefault(repr(dataclasses.asdict(env)), (env, path))
    # CartPole and LunarLander, the MinAtar and Atari games, board games, Box2D and MuJoCo with continuous actions,
    # the MPE worlds and GoBigger
    assert len(envs) >= 2 + 5 + 6 + 1 + 6 + 2 + 1
    rng = np.random.default_rng(0)
    for env_config, path in envs.values():
        batch = EnvBatch([make_env(env_config)], [0])  # one row per agent of a multi-agent env
        spec = batch.spec
        try:
            for _ in range(3):  # random legal actions (board games refuse the others)
                observed = batch.observe()
                assert observed.obs.shape[1:] == spec.obs_shape and observed.obs.dtype == spec.obs_dtype, path
                if spec.action.is_discrete:
                    actions = np.array([rng.choice(np.flatnonzero(legal)) for legal in observed.legal], np.int64)
                else:
                    actions = spec.action.random(rng, (len(observed),))
                    assert spec.action.contains(actions).all(), path
                step = batch.step(actions)
                assert step.final.obs.shape[1:] == spec.obs_shape and step.final.obs.dtype == spec.obs_dtype, path
        finally:
            batch.close()


def test_override_is_checked_like_the_file():
    assert load_config(CARTPOLE, ["learner.batch_size=64"]).learner.batch_size == 64
    with pytest.raises(ConfigError, match="learner.nope: unknown key"):
        load_config(CARTPOLE, ["learner.nope=1"])


def test_config_is_frozen():
    config = load_config(CARTPOLE)
    with pytest.raises(AttributeError):
        config.learner.batch_size = 3


@pytest.mark.parametrize("service", ["launch", "collector", "arranger", "learner", "evaluator"])
def test_every_command_exits_2_on_a_bad_config_before_starting(tmp_path, service):
    path = _write(tmp_path, "collector:\n  num_envs: -1\n")
    args = [str(path)] if service == "launch" else ["--config", str(path)]
    result = subprocess.run([sys.executable, "-m", "zenzero.cli", service, *args], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2
    assert "collector.num_envs: expected a value >= 1, got -1" in result.stderr


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "none.yaml")


def test_temperature_schedule():
    schedule = [[0, 1.0], [10, 0.5], [20, 0.25]]
    assert [temperature_at(schedule, s) for s in (0, 9, 10, 19, 20, 10**6)] == [1.0, 1.0, 0.5, 0.5, 0.25, 0.25]


@pytest.mark.parametrize("overrides, message", [
    (["algorithm.search=stochastic", "algorithm.network=zenzero.testing.fakes:FakeNetwork"],
     "algorithm.search 'stochastic' needs a network with afterstate steps, which algorithm.network "
     "'zenzero.testing.fakes:FakeNetwork' has not; mlp and set have them"),
    (["env.id=Pendulum-v1"], "algorithm.search 'muzero' searches over every action"),
    (["algorithm.search=alphazero"],
     "env.id must be one of tictactoe, connect_four, gomoku, go, nim, got 'CartPole-v0'"),
    (["algorithm.unroll_steps=0"], "unroll_steps: 0 trains no dynamics, which algorithm.search 'muzero' plans with"),
    (["algorithm.search=alphazero", "env.id=connect_four", "evaluator.opponent=perfect"],
     "evaluator.opponent 'perfect' searches the whole game tree"),
    (["algorithm.search=alphazero", "env.id=tictactoe", "arranger.reanalyze_ratio=0.5"],
     "arranger.reanalyze_ratio: algorithm.search 'alphazero' plans with the games' rules"),
    (["algorithm.search=stochastic", "algorithm.value_prefix_horizon=5"],
     "algorithm.value_prefix_horizon: algorithm.search 'stochastic' does not take a value prefix (muzero, gumbel and "
     "sampled do)"),
    (["algorithm.search=gumbel", "algorithm.true_chance_codes=true"],
     "algorithm.true_chance_codes: algorithm.search 'gumbel' searches no chance nodes (stochastic does)"),
    (["algorithm.search=mcts"], "algorithm.search: unknown algorithm 'mcts' (known: muzero, gumbel, sampled, "),
    (["algorithm.network=nowhere:Net"], "algorithm.network: cannot import 'nowhere:Net'"),
    (["algorithm.network=zenzero.testing.fakes:FakeNetwork", "algorithm.value_prefix_horizon=5"],
     "network 'zenzero.testing.fakes:FakeNetwork' has no value prefix (its recurrent takes no reset); mlp, resnet "
     "and set have one"),
])
def test_settings_the_services_could_not_run_together_stop_launch_with_exit_2(overrides, message, capsys):
    from zenzero import cli

    status = cli.main(["launch", str(CARTPOLE), *[f"--set={o}" for o in overrides]])
    assert status == 2
    assert message in capsys.readouterr().err


def test_the_launchers_checks_of_built_in_networks_do_not_import_torch():
    # five processes import torch once the run starts; the launcher itself need not (2.5 s and 190 MB)
    code = ("import sys; from zenzero.cli import check_run_config; from zenzero.config import load_config; "
            "[check_run_config(load_config(c)) for c in sys.argv[1:]]; print(sorted(m for m in sys.modules "
            "if m.split('.')[0] == 'torch')[:1])")
    configs = [CARTPOLE, "configs/game2048_stochastic_muzero.yaml", "configs/minatar/breakout_efficientzero.yaml",
               "configs/connect_four_alphazero.yaml"]
    result = subprocess.run([sys.executable, "-c", code, *map(str, configs)], capture_output=True, text=True,
                            timeout=120, check=True)
    assert result.stdout.strip() == "[]"


def test_a_run_may_have_no_goal():
    assert load_config(CARTPOLE, ["run.goal_return=null"]).run.goal_return is None
    assert load_config("configs/mpe/simple_spread_muzero.yaml").run.goal_return is None
    with pytest.raises(ConfigError, match="run.goal_return: expected a number"):
        load_config(CARTPOLE, ["run.goal_return=high"])
