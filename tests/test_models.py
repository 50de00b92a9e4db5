"""The model protocol: every network's outputs have the shapes its docstring says, through the registry."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import CARTPOLE

from zenzero.algorithms import make_trainer
from zenzero.config import AlgorithmConfig, ConfigError, load_config
from zenzero.games import TicTacToe
from zenzero.learning.losses import scale_gradient, unroll
from zenzero.models.capabilities import AFTERSTATE, BUILT_IN, VALUE_PREFIX, capabilities_of, network_capabilities
from zenzero.models.inference import InferenceModel
from zenzero.models.mlp import MLPNetwork
from zenzero.models.params import ParamsError, export_params
from zenzero.models.protocol import NetworkOutput, RecurrentOutput, RootOutput, SimulatorModel
from zenzero.models.registry import NETWORKS, make_model
from zenzero.specs import ActionSpec, EnvSpec

B = 5
CASES = {
    # network: (overrides, env spec, latent shape)
    "mlp": (["algorithm.latent_size=12", "algorithm.hidden_size=16"], EnvSpec.discrete((4,), 3), (12,)),
    "resnet": (["algorithm.channels=8", "algorithm.hidden_size=16", "algorithm.head_channels=2"],
               EnvSpec.discrete((4, 96, 96), 6, "uint8"), (8, 6, 6)),  # Atari-sized frames, cut 16-fold
    "set": (["algorithm.latent_size=12", "algorithm.hidden_size=16"], EnvSpec.discrete((6, 10), 3), (12,)),
}


def _config(network: str, overrides: list[str]):
    return load_config(CARTPOLE, [f"algorithm.network={network}", "algorithm.value_support_size=10",
                                  "algorithm.reward_support_size=4", *overrides])


def _obs(spec: EnvSpec) -> torch.Tensor:
    if spec.obs_dtype == "uint8":
        return torch.randint(0, 256, (B, *spec.obs_shape), dtype=torch.uint8)
    return torch.randn(B, *spec.obs_shape)


def test_every_registered_network_has_a_shape_case():
    assert set(NETWORKS) == set(CASES)


def test_the_launchers_table_of_what_each_network_can_do_is_what_its_class_does():
    assert {name: capabilities_of(cls) for name, cls in NETWORKS.items()} == BUILT_IN
    assert network_capabilities("zenzero.testing.fakes:FakeNetwork") == frozenset()  # read from the class
    assert network_capabilities("mlp") == {AFTERSTATE, VALUE_PREFIX}


@pytest.mark.parametrize("network", sorted(CASES))
def test_network_outputs_have_the_documented_shapes(network):
    overrides, spec, latent = CASES[network]
    net = make_model(spec, _config(network, overrides), seed=0)
    first = net.initial(_obs(spec))
    assert isinstance(first, NetworkOutput) and first.reward_logits is None
    assert tuple(first.latent.shape) == (B, *latent)
    assert tuple(first.policy_logits.shape) == (B, spec.num_actions)
    assert tuple(first.value_logits.shape) == (B, 21)
    assert float(first.latent.detach().min()) >= 0.0 and float(first.latent.detach().max()) <= 1.0  # scaled per sample
    step = net.recurrent(first.latent, torch.randint(0, spec.num_actions, (B,)))
    assert tuple(step.latent.shape) == (B, *latent)
    assert tuple(step.policy_logits.shape) == (B, spec.num_actions)
    assert tuple(step.value_logits.shape) == (B, 21) and tuple(step.reward_logits.shape) == (B, 9)


@pytest.mark.parametrize("network", sorted(CASES))
def test_latents_are_min_max_scaled_unless_the_config_says_none(network):
    overrides, spec, _ = CASES[network]
    obs, action = _obs(spec), torch.randint(0, spec.num_actions, (B,))
    scaled = make_model(spec, _config(network, overrides), seed=0)
    plain = make_model(spec, _config(network, [*overrides, "algorithm.latent_scale=none"]), seed=0)
    plain.load_state_dict(scaled.state_dict())  # the same weights: only the scaling differs
    for net, in_unit_range in ((scaled, True), (plain, False)):
        first = net.initial(obs)
        step = net.recurrent(first.latent, action)
        for latent in (first.latent.detach().flatten(1), step.latent.detach().flatten(1)):
            assert bool(((latent.min(1).values == 0) & (latent.max(1).values == 1)).all()) == in_unit_range
    with pytest.raises(ConfigError, match="latent_scale"):
        _config(network, [*overrides, "algorithm.latent_scale=tanh"])


@pytest.mark.parametrize("network", sorted(CASES))
def test_with_the_consistency_loss_on_a_network_projects_its_latents(network):
    overrides, spec, _ = CASES[network]
    net = make_model(spec, _config(network, [*overrides, "algorithm.consistency_loss_weight=2",
                                             "algorithm.projection_size=6"]), seed=0)
    latent = net.initial(_obs(spec)).latent
    assert tuple(net.project(latent, with_prediction=False).shape) == (B, 6)
    assert tuple(net.project(latent, with_prediction=True).shape) == (B, 6)
    plain = make_model(spec, _config(network, overrides), seed=0)
    assert not any(name.startswith("projection.") for name in plain.state_dict())  # off: no parameters to send


@pytest.mark.parametrize("network", sorted(CASES))
def test_inference_model_gives_numpy_outputs_of_the_documented_shapes(network):
    overrides, spec, latent = CASES[network]
    model = InferenceModel(make_model(spec, _config(network, overrides), seed=0))
    root = model.initial(_obs(spec).numpy())
    assert isinstance(root, RootOutput)
    assert root.latent.shape == (B, *latent) and root.policy_logits.shape == (B, spec.num_actions)
    assert root.value.shape == (B,) and root.value.dtype == np.float32
    step = model.recurrent(root.latent, np.zeros(B, np.int64))
    assert isinstance(step, RecurrentOutput)
    assert step.latent.shape == (B, *latent) and step.reward.shape == (B,) and step.value.shape == (B,)
    with pytest.raises(TypeError, match="afterstate"):
        model.afterstate(root.latent, np.zeros(B, np.int64))


@pytest.mark.parametrize("network", sorted(CASES))
def test_published_parameters_load_into_a_fresh_network_and_foreign_ones_are_refused(network):
    overrides, spec, _ = CASES[network]
    config = _config(network, overrides)
    trained, fresh = InferenceModel(make_model(spec, config, seed=1)), InferenceModel(make_model(spec, config, seed=2))
    obs = _obs(spec).numpy()
    fresh.load(export_params(trained.net), version=3, learner_step=30)
    assert np.allclose(fresh.initial(obs).value, trained.initial(obs).value, atol=1e-5)
    assert (fresh.version, fresh.learner_step) == (3, 30)
    other = "resnet" if network == "mlp" else "mlp"
    other_spec = CASES[other][1]
    foreign = export_params(make_model(other_spec, _config(other, CASES[other][0])))
    with pytest.raises(ParamsError):
        fresh.check(foreign)


def test_the_resnet_takes_board_planes_without_downsampling():
    config = _config("resnet", ["algorithm.channels=4", "algorithm.downsample=false", "algorithm.head_channels=2"])
    game = TicTacToe()
    model = SimulatorModel(InferenceModel(make_model(EnvSpec.discrete(game.observation().shape, 9), config)))
    out = model.evaluate([game, game.clone()])
    assert out.policy_logits.shape == (2, 9) and out.value.shape == (2,)


def test_a_network_is_named_by_the_registry_or_as_module_class():
    spec = EnvSpec.discrete((4,), 3)
    assert type(make_model(spec, load_config(CARTPOLE, ["algorithm.network=zenzero.testing.fakes:FakeNetwork"]))
                ).__name__ == "FakeNetwork"
    with pytest.raises(ConfigError, match="algorithm.network: unknown network 'transformer'"):
        make_model(spec, load_config(CARTPOLE, ["algorithm.network=transformer"]))
    with pytest.raises(ConfigError, match="resnet.*needs observations \\[C, H, W\\]"):
        make_model(spec, load_config(CARTPOLE, ["algorithm.network=resnet"]))


CONTINUOUS = ActionSpec("continuous", (2,), 0, (-1.0, -2.0), (1.0, 2.0))


@pytest.mark.parametrize("network, obs_shape", [("mlp", (4,)), ("resnet", (2, 5, 5))])
@pytest.mark.parametrize("action, width", [(ActionSpec("discrete", (), 3), 3), (ActionSpec("factored", (2,), 5), 10),
                                           (CONTINUOUS, 4)])
def test_networks_take_every_kind_of_action_through_their_action_head(network, obs_shape, action, width):
    config = load_config(CARTPOLE, [f"algorithm.network={network}", "algorithm.downsample=false",
                                    "algorithm.channels=8"])
    net = make_model(EnvSpec(obs_shape, action), config, seed=0)
    out = net.initial(torch.rand(3, *obs_shape))
    assert out.policy_logits.shape == (3, width)
    actions = torch.from_numpy(action.random(np.random.default_rng(0), (3,)))
    nxt = net.recurrent(out.latent, actions)
    assert nxt.policy_logits.shape == (3, width) and torch.isfinite(nxt.reward_logits).all()
    other = net.recurrent(out.latent, torch.from_numpy(action.random(np.random.default_rng(1), (3,))))
    assert not torch.allclose(nxt.latent, other.latent)  # the action reaches the dynamics
    if action.kind == "continuous":  # Gaussian parameters: log standard deviations inside their bounds
        assert (out.policy_logits[:, 2:] >= -5).all() and (out.policy_logits[:, 2:] <= 2).all()


def test_a_search_over_every_action_refuses_continuous_actions_before_the_run_starts():
    from zenzero.cli import check_run_config

    with pytest.raises(ConfigError, match="'muzero' searches over every action.*use 'sampled'"):
        check_run_config(load_config(CARTPOLE, ["env.id=Pendulum-v1"]))
    check_run_config(load_config(CARTPOLE, ["env.id=Pendulum-v1", "algorithm.search=sampled"]))


def test_the_unroll_halves_the_gradient_only_of_hidden_states_passed_on_by_the_dynamics():
    """MuZero's pseudocode: scale_gradient(hidden_state, 0.5) after each recurrent step; the
    representation's output enters the first dynamics step unscaled."""
    x = torch.ones(1, requires_grad=True)
    (scale_gradient(x, 0.5) * 3).sum().backward()
    assert float(x.grad) == 1.5

    class Line(torch.nn.Module):  # latent' = latent (identity dynamics): gradients show the scaling alone
        value_support = reward_support = 1

        def initial(self, obs):
            return NetworkOutput(obs, obs, obs)

        def recurrent(self, latent, action):
            return NetworkOutput(latent * 1.0, latent, latent, latent)

    obs = torch.ones(1, 1, requires_grad=True)
    steps = unroll(Line(), obs, torch.zeros(1, 3, dtype=torch.long))
    steps[1].latent.sum().backward()  # the first dynamics step's output: no halving before it
    assert float(obs.grad) == 1.0
    obs.grad = None
    steps = unroll(Line(), obs, torch.zeros(1, 3, dtype=torch.long))
    steps[3].latent.sum().backward()  # two further dynamics steps: halved twice
    assert float(obs.grad) == 0.25


def test_services_flush_denormal_floats_to_zero():
    """Denormals slow CPU arithmetic several times (bench/perf/denormal.py: a trained CartPole learner 6.7 -> 69
    steps/s); every service sets torch up through configure_torch."""
    from zenzero.models.registry import configure_torch

    configure_torch()
    tiny = torch.tensor([1e-39], dtype=torch.float32)  # below float32's smallest normal, 1.2e-38
    assert float(tiny * 1.0) == 0.0 and torch.get_num_threads() == 1


def test_the_value_prefix_lstm_restarts_every_horizon_in_the_unroll():
    """With value_prefix_horizon 2, the unroll's third step starts from zero memory (the state of step 2
    with its memory zeroed gives the same value prefix), its second carries the first's memory."""
    spec = EnvSpec.discrete((4,), 2)
    algo = AlgorithmConfig(hidden_size=16, latent_size=8, value_support_size=5, reward_support_size=5,
                           value_prefix_horizon=2, lstm_hidden_size=6)
    torch.manual_seed(0)
    net = MLPNetwork(spec, algo)
    obs, actions = torch.randn(5, 4), torch.randint(0, 2, (5, 3))
    with torch.no_grad():
        steps = unroll(net, obs, actions, value_prefix_horizon=2)
        assert steps[0].latent.shape == (5, 8 + 2 * 6)  # the state and the LSTM's (h, c)
        assert torch.count_nonzero(steps[0].latent[:, 8:]) == 0
        state, _ = net.split(steps[2].latent)
        restarted = net.recurrent(net.latent_of(state), actions[:, 2], reset=torch.zeros(5, dtype=torch.bool))
        assert torch.allclose(steps[3].reward_logits, restarted.reward_logits, atol=1e-6)
        carried = net.recurrent(steps[2].latent, actions[:, 2], reset=torch.zeros(5, dtype=torch.bool))
        assert not torch.allclose(carried.reward_logits, restarted.reward_logits, atol=1e-4)
        second = net.recurrent(steps[1].latent, actions[:, 1], reset=torch.zeros(5, dtype=torch.bool))
        assert torch.allclose(steps[2].reward_logits, second.reward_logits, atol=1e-6)
        # the projection heads and predictions read the state, not the memory
        assert torch.equal(net.state_of(steps[3].latent), steps[3].latent[:, :8])


def test_running_observation_statistics_merge_batches_and_travel_with_the_weights():
    from zenzero.models.parts import RunningNorm
    from zenzero.specs import DataSpec

    rng = np.random.default_rng(0)
    data = rng.normal([3.0, -100.0], [0.5, 20.0], size=(300, 2)).astype(np.float32)
    norm = RunningNorm(2)
    assert torch.equal(norm(torch.tensor([[1.0, -2.0]])), torch.tensor([[1.0, -2.0]]))  # identity before any data
    for chunk in np.split(data, [10, 110]):
        norm.update(torch.from_numpy(chunk))
    assert np.allclose(norm.mean.numpy(), data.mean(0), atol=1e-3) and np.allclose(norm.var.numpy(), data.var(0),
                                                                                   rtol=1e-3)
    normalised = norm(torch.from_numpy(data)).numpy()
    assert np.allclose(normalised.mean(0), 0, atol=1e-3) and np.allclose(normalised.std(0), 1, atol=1e-3)
    assert norm(torch.tensor([[1e6, 0.0]]))[0, 0] == RunningNorm.CLIP
    # the trainer updates them from each batch, and they are published and checkpointed with the weights
    config = load_config(CARTPOLE, ["algorithm.normalize_obs=true", "algorithm.unroll_steps=2", "algorithm.td_steps=2"])
    spec = DataSpec.discrete((4,), 2)
    trainer = make_trainer(spec, config)
    from zenzero.replay.replay import Replay
    from zenzero.testing.fakes import segment

    replay = Replay(spec, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=rng)
    replay.insert(segment(spec, 20, obs=(rng.random((21, 4)) * 50 + 7).astype(np.float32)))
    trainer.train_step(replay.sample(16, 0, "test"))
    assert trainer.net.obs_norm.count == 16 and (trainer.net.obs_norm.mean > 20).all()
    params = export_params(trainer.net)
    assert {"obs_norm.mean", "obs_norm.var", "obs_norm.count"} <= params.keys()
    model = InferenceModel(make_model(spec.env, config))
    model.load(params, version=1, learner_step=1)
    assert torch.equal(model.net.obs_norm.mean, trainer.net.obs_norm.mean)
    fresh = make_trainer(spec, config)
    fresh.load_state(trainer.state())
    assert torch.equal(fresh.net.obs_norm.var, trainer.net.obs_norm.var)
