"""`zenzero eval CHECKPOINT`: plays a saved network with the evaluator's agent, prints statistics of its
returns (mean, std, median, IQM, CVaR) and can record the first episode as a GIF. In a board game it plays
the evaluator's opponent (`--set evaluator.opponent=...`), half the games as each side, and prints the
win, draw and loss rates."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from zenzero.acting.evaluation import Recorder, evaluate, match_metrics, play_match
from zenzero.algorithms import algorithm_of, check_algorithm, make_agent
from zenzero.bus.runtime import Timer
from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError
from zenzero.envs.factory import make_env
from zenzero.models.inference import InferenceModel

CVAR_LEVEL = 0.10  # CVaR 10%: the mean of the worst 10% of the returns


class EvalError(ValueError):
    """Bad input to `zenzero eval`; the message names the file and what is wrong with it."""


class ProgressLine:
    """Prints how many episodes have finished to stderr every `interval_s` (a long evaluation is not silent)."""

    def __init__(self, interval_s: float = 15.0):
        self.timer = Timer(interval_s)
        self.started = time.monotonic()

    def __call__(self, finished: int, total: int) -> None:
        if self.timer.due():
            print(f"[{time.monotonic() - self.started:5.0f} s] {finished} of {total} finished", file=sys.stderr,
                  flush=True)


def return_statistics(returns: list[float], cvar_level: float = CVAR_LEVEL) -> dict[str, float]:
    """Returns mean, std (ddof 0, as the evaluator), median, IQM, CVaR, min and max of the returns.

    IQM is the mean of the middle half (floor(n/4) returns cut at each end, as scipy's trim_mean(0.25));
    CVaR at `cvar_level` is the mean of the worst ceil(level * n) returns (at least one).
    """
    x = np.sort(np.asarray(returns, dtype=float))
    n = len(x)
    cut = n // 4
    worst = max(1, int(np.ceil(cvar_level * n - 1e-9)))
    return {"mean": float(x.mean()), "std": float(x.std()), "median": float(np.median(x)),
            "iqm": float(x[cut:n - cut].mean()), "cvar": float(x[:worst].mean()),
            "min": float(x[0]), "max": float(x[-1])}


def load_checkpoint(path: str | Path) -> dict:
    """Returns a checkpoint's contents (weights_final.pt, weights_best.pt or learner/checkpoint.pt); raises
    EvalError."""
    import torch

    from zenzero.learning.checkpoint import read_checkpoint

    path = Path(path)
    if not path.is_file():
        raise EvalError(f"{path}: no such checkpoint file")
    try:
        state = read_checkpoint(path)
    except ValueError as exc:
        raise EvalError(f"{path}: {exc}") from None
    if not isinstance(state, dict) or not isinstance(state.get("net"), dict):
        raise EvalError(f"{path}: not a zenzero checkpoint (expected a dict with the network's state dict "
                        f"under 'net', as weights_final.pt, weights_best.pt and learner/checkpoint.pt hold)")
    if not all(isinstance(v, torch.Tensor) for v in state["net"].values()):
        raise EvalError(f"{path}: 'net' is not a state dict of tensors")
    return state


def find_config(checkpoint: str | Path, config: str | None) -> Path:
    """Returns the config to use: `config`, else config.yaml beside the checkpoint or one folder up."""
    if config is not None:
        return Path(config)
    here = Path(checkpoint).resolve().parent
    for folder in (here, here.parent):
        if (folder / "config.yaml").is_file():
            return folder / "config.yaml"
    raise EvalError(f"{checkpoint}: no config.yaml beside it or in its parent folder; pass --config CONFIG")


def model_of(state: dict, path: Path, config, spec) -> InferenceModel:
    """Returns the checkpoint's network as an InferenceModel; raises EvalError if it does not fit."""
    from zenzero.models.params import ParamsError, load_params
    from zenzero.models.registry import make_model

    net = make_model(spec, config, needs=algorithm_of(config).needs)
    try:
        load_params(net, {name: t.detach().numpy() for name, t in state["net"].items()})
    except ParamsError as exc:
        raise EvalError(f"{path}: does not fit the config's model ({exc}); is --config the run's config?") from None
    model = InferenceModel(net)
    model.version = int(state.get("version", 0))
    model.learner_step = int(state.get("step", 0))
    return model


def make_render_env(env_config: EnvConfig):
    """Returns the environment made with render_mode="rgb_array"; raises EvalError if it cannot be."""
    import os

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame without a display
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        return make_env(env_config, training=False, render_mode="rgb_array")
    except EnvError as exc:
        raise EvalError(f"--record: {exc} (does the environment take render_mode='rgb_array'?)") from None


def frame_of(env, step: int, total: float) -> np.ndarray:
    """Returns the env's rendering [H, W, 3] uint8 with "step N  return R" written on it."""
    from PIL import Image, ImageDraw

    frame = env.render()
    array = np.asarray(frame) if frame is not None else None
    if array is None or array.ndim != 3 or array.shape[2] not in (3, 4):
        raise EvalError(f"env.id {getattr(env, 'env_id', '?')!r}: render() with render_mode='rgb_array' gave no "
                        "[H, W, 3] image")
    image = Image.fromarray(np.ascontiguousarray(array[:, :, :3], dtype=np.uint8))
    ImageDraw.Draw(image).text((6, 4), f"step {step}  return {total:g}", fill=(0, 0, 0))
    return np.asarray(image)


def write_gif(frames: list[np.ndarray], path: Path, fps: int = 30) -> None:
    """Writes the frames as an animated GIF that loops, at `fps` frames per second.

    Every frame is mapped onto one palette taken from the first (rendered scenes keep their colours), which
    is several times faster than a palette per frame.
    """
    from PIL import Image

    palette = Image.fromarray(frames[0]).quantize(colors=128, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=max(1, round(1000 / fps)), loop=0)


def main(args) -> int:
    """`zenzero eval`: prints the return statistics (and writes --record); returns 0, or 2 for bad input."""
    try:
        return _eval(args)
    except EvalError as exc:
        print(f"zenzero eval: {exc}", file=sys.stderr)
        return 2


def _eval(args) -> int:
    from zenzero.models.registry import configure_torch

    if args.episodes < 1:
        raise EvalError(f"--episodes {args.episodes}: expected at least 1")
    record = _record_path(args.record)
    checkpoint = Path(args.checkpoint)
    config_path, config, spec, model = load_for_eval(checkpoint, args.config, args.overrides)
    agent, simulations = evaluation_agent(config, spec, model, args.seed)
    episodes = f"{args.episodes} episode{'s' if args.episodes > 1 else ''}"
    print(f"checkpoint {checkpoint} (learner step {model.learner_step}, weights v{model.version}), config "
          f"{config_path}: {config.env.id}, {algorithm_of(config).name} search, {episodes}, {simulations} "
          f"simulations, seed {args.seed}", flush=True)
    configure_torch()  # as the services
    if spec.num_players == 2:
        return _match(config, agent, args)
    recorder = Recorder(make_render_env(config.env), frame_of) if record is not None else None
    played = evaluate(config.env, agent, args.episodes, args.seed, first_env=recorder, progress=ProgressLine(),
                      num_envs=config.evaluator.num_envs)
    returns = played.totals
    stats = return_statistics(returns)
    print("returns: " + " ".join(f"{r:g}" for r in returns))
    if len(played.agent_names) > 1:
        teams = played.teams()
        means = teams if len(teams) > 1 else dict(zip(played.agent_names, played.per_agent.T))
        print("mean return per " + ("team" if len(teams) > 1 else "agent") + ": "
              + "  ".join(f"{name} {np.nanmean(v):.2f}" for name, v in means.items()))
    print(f"mean {stats['mean']:.2f}  std {stats['std']:.2f}  median {stats['median']:.2f}  "
          f"IQM {stats['iqm']:.2f}  CVaR {CVAR_LEVEL:.0%} {stats['cvar']:.2f}  "
          f"min {stats['min']:.2f}  max {stats['max']:.2f}")
    if recorder is not None:
        frames = recorder.frames
        try:
            write_gif(frames, record)
        except OSError as exc:
            raise EvalError(f"--record {record}: cannot write: {exc}") from None
        print(f"recorded episode (seed {args.seed}): return {returns[0]:g}, {len(frames) - 1} steps, "
              f"{len(frames)} frames -> {record}")
    return 0


def _match(config, agent, args) -> int:
    """Plays --episodes games against the evaluator's opponent and prints the rates as each side."""
    from zenzero.games.opponents import make_opponent

    if args.record is not None:
        raise EvalError("--record: board games are not rendered as images")
    ecfg = config.evaluator
    opponent = make_opponent(ecfg.opponent, simulations=ecfg.opponent_simulations, seed=args.seed)
    metrics = match_metrics(play_match(config.env, agent, opponent, args.episodes, args.seed,
                                       progress=ProgressLine(), num_envs=ecfg.num_envs))
    print(f"against {opponent.name}: mean outcome {metrics['eval_return_mean']:.3f} (1 win, 0 draw, -1 loss)")
    for side, label in (("", "all games"), ("first_", "moving first"), ("second_", "moving second")):
        if f"eval_{side}win_rate" in metrics:
            won, drew, lost = (metrics[f"eval_{side}{name}_rate"] for name in ("win", "draw", "loss"))
            print(f"{label:>13}: won {won:.1%}  drew {drew:.1%}  lost {lost:.1%}")
    return 0


def _record_path(record: str | None) -> Path | None:
    """Returns the GIF path of --record (None without it); raises EvalError for another suffix or folder."""
    if record is None:
        return None
    path = Path(record)
    if path.suffix.lower() != ".gif":
        raise EvalError(f"--record {path}: only .gif files can be written (got {path.suffix or 'no suffix'!r})")
    if not path.resolve().parent.is_dir():
        raise EvalError(f"--record {path}: folder {path.resolve().parent} does not exist")
    return path


def evaluation_agent(config, spec, model, seed: int, simulations: int = 0):
    """Returns (the agent the evaluator would play with, its simulations): `simulations`, else the
    evaluator's, else the algorithm's."""
    simulations = simulations or config.evaluator.num_simulations or config.algorithm.num_simulations
    return make_agent(model, config, spec.action, np.random.default_rng(seed), num_simulations=simulations), simulations


def load_for_eval(checkpoint: Path, config: str | None, overrides: list[str]):
    """Returns (config path, Config, EnvSpec, InferenceModel) of a checkpoint; raises EvalError naming what is
    wrong."""
    from zenzero.config import ConfigError, load_config
    from zenzero.envs.factory import env_spec

    state = load_checkpoint(checkpoint)
    config_path = find_config(checkpoint, config)
    try:
        loaded = load_config(config_path, overrides)
        spec = env_spec(loaded.env)
        check_algorithm(loaded, spec)
        return config_path, loaded, spec, model_of(state, checkpoint, loaded, spec)
    except (ConfigError, EnvError) as exc:
        raise EvalError(f"{config_path}: {exc}") from None
