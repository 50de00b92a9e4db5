"""The `zenzero` command: `launch` a whole run, or start one service of a run."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from pathlib import Path

from zenzero.config import Config, ConfigError, load_config

# every service is a module with `run(runtime: ServiceRuntime) -> int`, started the same way
SERVICES = {
    "collector": "zenzero.services.collector.main",
    "arranger": "zenzero.services.arranger.main",
    "learner": "zenzero.services.learner.main",
    "evaluator": "zenzero.services.evaluator.main",
    "reanalyzer": "zenzero.services.reanalyzer.main",
}
CHECKPOINT_HELP = "weights_final.pt, weights_best.pt or learner/checkpoint.pt of a run directory"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="zenzero", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a config value (YAML syntax), e.g. --set learner.batch_size=64")

    launch = sub.add_parser("launch", help="start a router and every service of a run on this machine")
    launch.add_argument("config", nargs="?", help="YAML config file, e.g. configs/cartpole_muzero.yaml")
    launch.add_argument("--resume", metavar="RUN_DIR", default=None,
                        help="continue a stopped run in its directory (with its config.yaml; --set still applies)")
    launch.add_argument("--hosts", metavar="FILE", default=None,
                        help="a hosts file (deploy/hosts.yaml): the run spans the hosts it names, with --role")
    launch.add_argument("--role", choices=("head", "worker"), default=None,
                        help="with --hosts: start this host's part of the run (head: the router and every service "
                             "but the workers' collectors; worker: this host's collectors)")
    launch.add_argument("--host", default=None,
                        help="with --role worker: this host's name in the hosts file (default: the hostname)")
    common(launch)
    for name in SERVICES:
        p = sub.add_parser(name, help=f"start one {name} of a run")
        p.add_argument("--config", required=True, help="YAML config file of the run")
        p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                       help="router endpoint, e.g. tcp/HEAD:7447 (default: the config's bus.router)")
        p.add_argument("--id", default=None, help="this process's id in the run (default: service-host-pid)")
        p.add_argument("--run-dir", default=None, help="where the learner and arranger keep their checkpoints")
        p.add_argument("--certs", default=None, metavar="DIR",
                       help=f"connect with mutual TLS, with DIR/ca.pem and DIR/{name}.pem, .key (deploy/make_certs.py)")
        # set by the launcher: the service stops when that process is gone (no orphans of a killed launcher)
        p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
        common(p)
    monitor = sub.add_parser("monitor", help="watch a run's topics, members and metrics live")
    monitor.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                         help="router endpoint of the run (default: tcp/127.0.0.1:7447)")
    monitor.add_argument("--run", default=None, help="run name (default: the only run seen on the bus)")
    monitor.add_argument("--once", action="store_true", help="print one snapshot and exit")
    monitor.add_argument("--json", action="store_true",
                         help="print JSON: one snapshot with --once, else one line a second")
    monitor.add_argument("--window", type=float, default=3.0, help="seconds over which rates are measured")
    monitor.add_argument("--certs", default=None, metavar="DIR",
                         help="connect with mutual TLS, with DIR/ca.pem and DIR/monitor.pem, .key (a monitor's "
                              "credentials from deploy/make_certs.py)")

    plot = sub.add_parser("plot", help="write PNG learning and loss curves of run directories")
    plot.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    plot.add_argument("--out", default=None, help="output PNG (default: learning_curves.png in the first RUN_DIR)")

    evaluate = sub.add_parser("eval", help="play evaluation episodes with a checkpoint and print statistics")
    evaluate.add_argument("checkpoint", help=CHECKPOINT_HELP)
    evaluate.add_argument("--episodes", type=int, default=20)
    evaluate.add_argument("--config", default=None, help="config of the run (default: config.yaml beside the run)")
    evaluate.add_argument("--record", default=None, metavar="FILE.gif", help="save the first episode as a GIF")
    evaluate.add_argument("--seed", type=int, default=0)
    common(evaluate)

    play = sub.add_parser("play", help="play a board game against a checkpoint in the terminal")
    play.add_argument("checkpoint", help=CHECKPOINT_HELP)
    play.add_argument("--side", choices=("first", "second"), default="first", help="whether you move first")
    play.add_argument("--simulations", type=int, default=0, help="the agent's simulations (default: the evaluator's)")
    play.add_argument("--config", default=None, help="config of the run (default: config.yaml beside the run)")
    play.add_argument("--seed", type=int, default=0)
    common(play)

    gtp = sub.add_parser("gtp", help="the agent of a Go checkpoint as a Go Text Protocol engine on stdin/stdout")
    gtp.add_argument("checkpoint", help=f"{CHECKPOINT_HELP} (of a Go run)")
    gtp.add_argument("--simulations", type=int, default=0, help="the agent's simulations (default: the evaluator's)")
    gtp.add_argument("--config", default=None, help="config of the run (default: config.yaml beside the run)")
    gtp.add_argument("--seed", type=int, default=0)
    common(gtp)
    return parser


def check_run_config(config: Config) -> None:
    """Raises ConfigError for settings that the services of a run could not work with together (checked
    here, above the layers that own each rule, before anything starts): the algorithm's rules from its entry
    in `zenzero.algorithms`, the limiter's band, the network's capabilities, the environment and the
    evaluator's opponents."""
    from zenzero.algorithms import check_algorithm
    from zenzero.envs.base import EnvError
    from zenzero.envs.credit import DIFFERENCE_WORLDS
    from zenzero.envs.factory import env_spec
    from zenzero.games import GAMES
    from zenzero.games.opponents import make_opponent
    from zenzero.models.capabilities import VALUE_PREFIX, built_in_with, network_capabilities
    from zenzero.replay.rate_limiter import LimiterError, build_limiter

    try:
        build_limiter(config)
    except LimiterError as exc:
        raise ConfigError(f"arranger.error_buffer: {exc}") from None
    algo = config.algorithm
    if algo.value_prefix_horizon and VALUE_PREFIX not in network_capabilities(algo.network):
        raise ConfigError(f"algorithm.value_prefix_horizon: network {algo.network!r} has no value prefix (its "
                          f"recurrent takes no reset); {built_in_with(VALUE_PREFIX)} have one")
    if config.env.training_reward == "difference" and config.env.id not in DIFFERENCE_WORLDS:
        raise ConfigError(f"env.training_reward: difference splits the team reward of {', '.join(DIFFERENCE_WORLDS)}; "
                          f"env.id {config.env.id!r} is not one of them")
    # the environment is made once here, before any service starts: an env that cannot be made is one line
    # and exit 2, not five processes that each fail
    try:
        spec = env_spec(config.env)
    except EnvError as exc:
        raise ConfigError(str(exc)) from None
    check_algorithm(config, spec)
    if config.evaluator.baselines or config.evaluator.versus:
        import numpy as np

        from zenzero.acting.baselines import make_baseline

        for key in ("baselines", "versus"):
            names = getattr(config.evaluator, key)
            if names and config.env.id in GAMES:
                raise ConfigError(f"evaluator.{key}: board games are measured against evaluator.opponent and "
                                  "evaluator.ladder instead")
            for name in names:
                try:
                    make_baseline(str(name), spec.action, config.env.kwargs, np.random.default_rng(0))
                except ValueError as exc:
                    raise ConfigError(f"evaluator.{key}: {exc}") from None
    if config.env.id in GAMES:
        for name in config.evaluator.ladder:
            try:
                make_opponent(str(name))
            except ValueError as exc:
                raise ConfigError(f"evaluator.ladder: {exc} or mctsN") from None
        if "perfect" in (config.evaluator.opponent, *config.evaluator.ladder) and config.env.id != "tictactoe":
            raise ConfigError(f"evaluator.opponent 'perfect' searches the whole game tree, which only TicTacToe's "
                              f"is small enough for; env.id is {config.env.id!r} (use lookahead or mcts)")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "monitor":
        from zenzero.tools.monitor import main as monitor_main
        return monitor_main(args)
    if args.command == "plot":
        from zenzero.tools.plot import main as plot_main
        return plot_main(args)
    if args.command == "eval":
        from zenzero.tools.eval import main as eval_main
        return eval_main(args)
    if args.command == "play":
        from zenzero.tools.play import main as play_main
        return play_main(args)
    if args.command == "gtp":
        from zenzero.tools.gtp import main as gtp_main
        return gtp_main(args)
    config_path = args.config
    if args.command == "launch":
        if (args.hosts is None) != (args.role is None):
            print("zenzero launch: --hosts FILE and --role head|worker go together", file=sys.stderr)
            return 2
        if (config_path is None) == (args.resume is None):
            print("zenzero launch: give either a CONFIG file or --resume RUN_DIR", file=sys.stderr)
            return 2
        if args.resume is not None:
            config_path = str(Path(args.resume) / "config.yaml")
            if not Path(config_path).is_file():
                print(f"zenzero launch: {args.resume} is not a run directory (it has no config.yaml)", file=sys.stderr)
                return 2
    try:
        config: Config = load_config(config_path, args.overrides)
        check_run_config(config)
    except ConfigError as exc:
        print(f"zenzero: config error: {exc}", file=sys.stderr)
        return 2
    if args.command == "launch":
        if args.hosts is not None:
            from zenzero.deploy.hosts import HostsError, load_hosts
            from zenzero.tools.hosts_launch import launch_head, launch_worker

            try:
                hosts = load_hosts(args.hosts)
                if args.role == "worker":
                    return launch_worker(config, hosts, hosts.worker(args.host))
            except HostsError as exc:
                print(f"zenzero launch: {exc}", file=sys.stderr)
                return 2
            return launch_head(config, hosts, config_path, resume=args.resume)
        from zenzero.tools.launch import launch
        return launch(config, config_path, args.overrides, resume=args.resume)
    return run_service(args.command, config, ident=args.id, connect=args.connect, run_dir=args.run_dir,
                       certs=args.certs, parent_pid=args.parent_pid)


def run_service(service: str, config: Config, *, ident: str | None, connect: list[str] | None,
                run_dir: str | None, certs: str | None = None, parent_pid: int | None = None) -> int:
    """Runs one service as this process: its own session to the run's router; SIGINT and SIGTERM ask it to
    stop cleanly. Returns its exit status."""
    from zenzero.algorithms import data_spec
    from zenzero.bus.runtime import ServiceRuntime
    from zenzero.deploy.security import client_settings
    from zenzero.envs.factory import env_spec

    try:
        settings = client_settings(certs, service)
    except FileNotFoundError as exc:
        raise SystemExit(f"zenzero {service}: {exc}") from None
    run = importlib.import_module(SERVICES[service]).run
    with ServiceRuntime.open(service, config, ident=ident, connect=connect, run_dir=run_dir, settings=settings,
                             parent_pid=parent_pid, spec=data_spec(env_spec(config.env), config)) as runtime:
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda sig, _frame: runtime.stop(f"signal {signal.Signals(sig).name}"))
        return run(runtime)


if __name__ == "__main__":
    sys.exit(main())
