"""The `zenzero` command: `launch` a whole run, or start one service of a run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from zenzero.config import Config, ConfigError, load_config

SERVICES = ("collector", "arranger", "learner", "evaluator", "reanalyzer")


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
    common(launch)
    for name in SERVICES:
        p = sub.add_parser(name, help=f"start one {name} of a run")
        p.add_argument("--config", required=True, help="YAML config file of the run")
        p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                       help="router endpoint, e.g. tcp/HEAD:7447 (default: the config's bus.router)")
        p.add_argument("--id", default=None, help="this process's id in the run (default: service-host-pid)")
        p.add_argument("--run-dir", default=None, help="where the learner and arranger keep their checkpoints")
        common(p)
    monitor = sub.add_parser("monitor", help="watch a run's topics, members and metrics live")
    monitor.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                         help="router endpoint of the run (default: tcp/127.0.0.1:7447)")
    monitor.add_argument("--run", default=None, help="run name (default: the only run seen on the bus)")
    monitor.add_argument("--once", action="store_true", help="print one snapshot and exit")
    monitor.add_argument("--json", action="store_true", help="print JSON: one snapshot with --once, else one line a second")
    monitor.add_argument("--window", type=float, default=3.0, help="seconds over which rates are measured")

    plot = sub.add_parser("plot", help="write PNG learning and loss curves of run directories")
    plot.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    plot.add_argument("--out", default=None, help="output PNG (default: learning_curves.png in the first RUN_DIR)")

    evaluate = sub.add_parser("eval", help="play evaluation episodes with a checkpoint and print statistics")
    evaluate.add_argument("checkpoint", help="weights_final.pt or learner/checkpoint.pt of a run directory")
    evaluate.add_argument("--episodes", type=int, default=20)
    evaluate.add_argument("--config", default=None, help="config of the run (default: config.yaml beside the run)")
    evaluate.add_argument("--record", default=None, metavar="FILE.gif", help="save the first episode as a GIF")
    evaluate.add_argument("--seed", type=int, default=0)
    common(evaluate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "monitor":
        from zenzero.monitor import main as monitor_main
        return monitor_main(args)
    if args.command == "plot":
        from zenzero.plotting import main as plot_main
        return plot_main(args)
    if args.command == "eval":
        from zenzero.evaluation import main as eval_main
        return eval_main(args)
    config_path = args.config
    if args.command == "launch":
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
    except ConfigError as exc:
        print(f"zenzero: config error: {exc}", file=sys.stderr)
        return 2
    if args.command == "launch":
        from zenzero.launch import launch
        return launch(config, config_path, args.overrides, resume=args.resume)
    if args.command == "arranger":
        from zenzero.services.arranger.main import run
        return run(config, args.id, args.connect, args.run_dir)
    if args.command == "collector":
        from zenzero.services.collector.main import run
    elif args.command == "evaluator":
        from zenzero.services.evaluator.main import run
    elif args.command == "reanalyzer":
        from zenzero.services.reanalyzer.main import run
    else:
        from zenzero.services.learner.main import run
        return run(config, args.id, args.connect, args.run_dir)
    return run(config, args.id, args.connect)


if __name__ == "__main__":
    sys.exit(main())
