"""Settings that follow the papers: reanalyze beside target bootstraps, root noise, the value prefix's memory,
the optimisers and their schedules, and the seeds of a run."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
import torch
from conftest import CARTPOLE

from zenzero.acting.reanalyze import reanalyze
from zenzero.algorithms import make_agent, make_trainer
from zenzero.bus.messages import ReanalyzeJob, ReanalyzeResult
from zenzero.config import ConfigError, load_config
from zenzero.config.seeds import service_seed
from zenzero.learning.losses import unroll
from zenzero.learning.optim import learning_rate_at, make_optimizer
from zenzero.models.protocol import RecurrentOutput, RootOutput
from zenzero.models.registry import make_inference_model, make_model
from zenzero.replay.arranger import Arranger
from zenzero.replay.replay import Replay
from zenzero.search import GaussianSampler, SearchParams, sampled_search
from zenzero.specs import DataSpec, EnvSpec
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((4,), 2)
SMALL = ["algorithm.hidden_size=16", "algorithm.latent_size=8", "algorithm.value_support_size=5",
         "algorithm.reward_support_size=2"]


def _arranger(*overrides: str) -> Arranger:
    config = load_config(CARTPOLE, ["arranger.min_size=10", "learner.batch_size=8", "arranger.reanalyze_ratio=0.5",
                                    "arranger.prioritized=false", *overrides])
    arranger = Arranger(SPEC, config, None, log=logging.getLogger("t"), rng=np.random.default_rng(0))
    for seq in range(4):
        arranger.offer(segment(SPEC, 10, seq=seq, root_values=np.full(11, 7.0, np.float32)), b"")
    arranger.store_pending()
    return arranger


def test_with_target_bootstraps_reanalyzers_refresh_the_policies_and_leave_the_values_to_the_target_network():
    arranger = _arranger("algorithm.value_bootstrap=target")
    job = arranger.make_job("a", now=0.0)
    assert len(job.obs) > 0 and len(job.value_obs) == 0  # no value half: the learner recomputes every value
    sampled = arranger.jobs[job.job_id].batch
    fresh = np.tile(np.array([1.0, 0.0], np.float32), (len(job.obs), 1))
    assert arranger.complete_job(ReanalyzeResult(sender="w", job_id=job.job_id, model_version=1, policies=fresh,
                                                 values=np.zeros(0, np.float32)))
    served = arranger.next_batch(8, "a")
    assert arranger.counts["reanalyzed_batches"] == 1
    assert np.array_equal(served.target_values, sampled.target_values)
    assert not np.array_equal(served.target_policies, sampled.target_policies)
    # with stored bootstraps the same job asks for values, and a result without them is refused
    stored = _arranger()
    job = stored.make_job("a", now=0.0)
    assert len(job.value_obs) > 0
    assert not stored.complete_job(ReanalyzeResult(sender="w", job_id=job.job_id, model_version=1,
                                                   policies=np.full((len(job.obs), 2), 0.5, np.float32),
                                                   values=np.zeros(0, np.float32)))


def _job(n: int = 16) -> ReanalyzeJob:
    return ReanalyzeJob(sender="a", job_id=0, obs=np.zeros((n, 4), np.float32), legal_masks=np.ones((n, 3), bool),
                        to_play=np.full(n, -1, np.int8), value_obs=np.zeros((0, 4), np.float32))


def _blank(*overrides: str):
    """Returns a config and a learned model that knows nothing: uniform policies, values and rewards 0."""
    config = load_config(CARTPOLE, [*SMALL, "algorithm.zero_init_heads=true", *overrides])
    return config, make_inference_model(EnvSpec.discrete((4,), 3), config)


def test_reanalysis_searches_with_the_collectors_root_noise_unless_told_not_to():
    config, model = _blank("algorithm.num_simulations=8")
    spec = DataSpec(EnvSpec.discrete((4,), 3), 3)
    agent = make_agent(model, config, spec.action, np.random.default_rng(0))
    quiet = [reanalyze(agent, _job(), spec, "r", root_noise=False).policies for _ in range(2)]
    noisy = [reanalyze(agent, _job(), spec, "r", root_noise=True).policies for _ in range(2)]
    # a model that knows nothing: without noise every row searches alike, with it the rows' visits differ
    assert np.array_equal(quiet[0], quiet[1]) and (quiet[0] == quiet[0][0]).all()
    assert not (noisy[0] == noisy[0][0]).all() and not np.array_equal(noisy[0], noisy[1])


def test_sampled_search_mixes_dirichlet_noise_into_the_roots_sampled_priors():
    """K draws of a continuous action have equal priors, so one simulation always visits the first slot;
    with the noise at full weight the first visit follows the noise's largest share, which moves between rows."""
    n, k = 64, 4
    root = RootOutput(np.zeros((n, 1), np.float32), np.zeros((n, 2), np.float32), np.zeros(n, np.float32))

    def recurrent(latent, action):  # a model that knows nothing: mean 0, log std 0, value and reward 0
        m = len(latent)
        return RecurrentOutput(np.zeros((m, 1), np.float32), np.zeros(m, np.float32), np.zeros((m, 2), np.float32),
                               np.zeros(m, np.float32))

    def first_visits(root_noise: bool) -> np.ndarray:
        params = SearchParams(num_simulations=1, dirichlet_weight=1.0, dirichlet_alpha=0.3)
        result, _ = sampled_search(root, recurrent, GaussianSampler(k, [-1.0], [1.0]), params,
                                   np.random.default_rng(1), root_noise=root_noise)
        return result.visit_counts.argmax(1)

    assert set(first_visits(False)) == {0}
    assert len(set(first_visits(True))) == k


def test_the_sampling_temperature_reaches_the_samplers():
    config = load_config(CARTPOLE, ["algorithm.search=sampled", "algorithm.sampling_temperature=2.0"])
    agent = make_agent(_blank()[1], config, EnvSpec.discrete((4,), 2).action, np.random.default_rng(0))
    assert agent.policy.sampling_temperature == 2.0


def test_the_value_prefix_memory_keeps_its_whole_gradient_through_the_unroll():
    """EfficientZero halves the gradient of the hidden state passed on at each unroll step, not the LSTM's
    memory packed behind it: the gradient reaching step 1's memory is the unscaled one, its state's half."""
    config = load_config(CARTPOLE, [*SMALL, "algorithm.value_prefix_horizon=5", "algorithm.lstm_hidden_size=6"])
    net = make_model(EnvSpec.discrete((4,), 2), config, seed=0)
    obs, actions = torch.randn(3, 4), torch.tensor([[0, 1], [1, 1], [0, 0]])
    steps = unroll(net, obs, actions, value_prefix_horizon=5)
    reached = steps[1].latent
    reached.retain_grad()
    steps[2].reward_logits.square().sum().backward()
    scaled = reached.grad
    # the same step without any scaling
    first = net.recurrent(net.initial(obs).latent, actions[:, 0], reset=torch.ones(3, dtype=torch.bool))
    plain = first.latent.detach().requires_grad_()
    net.recurrent(plain, actions[:, 1], reset=torch.zeros(3, dtype=torch.bool)).reward_logits.square().sum().backward()
    s = net.prefix.state_size
    assert torch.allclose(scaled[:, s:], plain.grad[:, s:]) and plain.grad[:, s:].abs().sum() > 0
    assert torch.allclose(scaled[:, :s], 0.5 * plain.grad[:, :s])


@pytest.mark.parametrize("schedule, expected", [
    ("constant", [0.1, 0.1, 0.1, 0.1]),
    ("exponential", [0.1, 0.1 * 0.1 ** 0.5, 0.01, 0.001]),   # MuZero: rate ** (t / decay_steps)
    ("step", [0.1, 0.1, 0.01, 0.001]),                         # EfficientZero: rate ** floor(t / decay_steps)
    ("cosine", [0.1, 0.05, 0.0, 0.0]),
])
def test_learning_rate_schedules_after_a_linear_warm_up(schedule, expected):
    config = load_config(CARTPOLE, ["learner.learning_rate=0.1", "learner.warmup_steps=4", "learner.lr_decay_steps=10",
                                    f"learner.lr_schedule={schedule}", "learner.lr_decay_rate=0.1"]).learner
    assert [learning_rate_at(s, config) for s in range(4)] == pytest.approx([0.025, 0.05, 0.075, 0.1])
    assert [learning_rate_at(4 + t, config) for t in (0, 5, 10, 20)] == pytest.approx(expected)


@pytest.mark.parametrize("name, cls", [("adam", torch.optim.Adam), ("adamw", torch.optim.AdamW),
                                       ("sgd", torch.optim.SGD)])
def test_the_optimiser_is_the_one_the_config_names(name, cls):
    config = load_config(CARTPOLE, [f"learner.optimizer={name}", "learner.momentum=0.8"]).learner
    optimizer = make_optimizer(torch.nn.Linear(2, 2).parameters(), config)
    assert type(optimizer) is cls and optimizer.param_groups[0]["weight_decay"] == config.weight_decay
    if name == "sgd":
        assert optimizer.param_groups[0]["momentum"] == 0.8


def test_the_trainer_follows_the_schedule_and_a_resumed_one_goes_on_from_its_step():
    overrides = [*SMALL, "learner.optimizer=sgd", "learner.learning_rate=0.2", "learner.warmup_steps=3",
                 "learner.lr_schedule=step", "learner.lr_decay_steps=2", "learner.lr_decay_rate=0.5",
                 "algorithm.unroll_steps=2", "algorithm.td_steps=2"]
    config = load_config(CARTPOLE, overrides)
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(SPEC, 10))
    trainer = make_trainer(SPEC, config)
    rates = [trainer.train_step(replay.sample(4, i, "t"))[0]["learning_rate"] for i in range(4)]
    assert rates == pytest.approx([0.2 / 3, 0.4 / 3, 0.2, 0.2])
    resumed = make_trainer(SPEC, config)
    resumed.load_state(trainer.state())
    assert [resumed.train_step(replay.sample(4, i, "t"))[0]["learning_rate"] for i in range(3)] == \
        pytest.approx([0.2, 0.1, 0.1])  # steps 4-6: 1-3 after the warm-up
    assert math.isclose(resumed.optimizer.param_groups[0]["momentum"], 0.9)


def test_a_consistency_loss_without_an_unroll_is_refused_naming_both_keys():
    with pytest.raises(ConfigError, match="consistency_loss_weight.*unroll_steps is 0"):
        load_config(CARTPOLE, ["algorithm.consistency_loss_weight=2", "algorithm.unroll_steps=0"])


def test_a_learner_waiting_for_reanalyzers_that_no_launcher_starts_is_refused():
    with pytest.raises(ConfigError, match="reanalyze_workers: 0 with arranger.reanalyze_ratio above 0"):
        load_config(CARTPOLE, ["arranger.reanalyze_ratio=0.5", "arranger.reanalyze_workers=0"])
    plain = ["arranger.reanalyze_ratio=0.5", "arranger.reanalyze_workers=0", "arranger.reanalyze_wait=false"]
    assert load_config(CARTPOLE, plain).arranger.reanalyze_workers == 0


def test_every_stream_of_a_run_derives_from_its_seed():
    collectors = {service_seed(7, "collector", f"collector-{i}") for i in range(16)}
    reanalyzers = {service_seed(7, "reanalyzer", f"reanalyzer-{i}") for i in range(4)}
    assert len(collectors) == 16 and len(reanalyzers) == 4  # no two processes of a kind share a stream
    services = {service_seed(7, name) for name in ("learner", "arranger", "evaluator")}
    assert len(services | collectors | reanalyzers) == 23
    assert service_seed(7, "collector", "collector-0") == service_seed(7, "collector", "collector-0")
    assert service_seed(8, "evaluator") != service_seed(7, "evaluator")
    assert all(0 <= s < 2**31 for s in collectors)
    with pytest.raises(ValueError, match="no random stream"):
        service_seed(7, "monitor")



def test_every_shipped_efficientzero_config_reanalyzes_as_the_paper_does():
    """EfficientZero re-searches the policy targets of 99% of each batch (its --revisit_policy_search_rate);
    a config named after it that did not would be MuZero with SSL and a value prefix."""
    configs = sorted(p for p in CARTPOLE.parent.rglob("*efficientzero*.yaml"))
    assert len(configs) >= 20
    for path in configs:
        config = load_config(path)
        assert config.algorithm.value_prefix_horizon > 0, path  # the value prefix: what makes it EfficientZero
        assert config.arranger.reanalyze_ratio == 0.99 and config.arranger.reanalyze_workers >= 1, path
