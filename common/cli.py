"""The `zenzero` command: `launch` a whole run, or start one service of a run."""

from __future__ import annotations

import argparse
import sys

from zenzero.config import Config, ConfigError, load_config

SERVICES = ("collector", "arranger", "learner", "evaluator", "reanalyzer")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="zenzero", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a config value (YAML syntax), e.g. --set learner.batch_size=64")

    launch = sub.add_parser("launch", help="start a router and every service of a run on this machine")
    launch.add_argument("config", help="YAML config file, e.g. configs/cartpole_muzero.yaml")
    common(launch)
    for name in SERVICES:
        p = sub.add_parser(name, help=f"start one {name} of a run")
        p.add_argument("--config", required=True, help="YAML config file of the run")
        p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                       help="router endpoint, e.g. tcp/HEAD:7447 (default: the config's bus.router)")
        p.add_argument("--id", default=None, help="this process's id in the run (default: service-host-pid)")
        p.add_argument("--run-dir", default=None, help="where the learner and arranger keep their checkpoints")
        common(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    config_path = args.config
    try:
        config: Config = load_config(config_path, args.overrides)
    except ConfigError as exc:
        print(f"zenzero: config error: {exc}", file=sys.stderr)
        return 2
    if args.command == "launch":
        from zenzero.launch import launch
        return launch(config, config_path, args.overrides)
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
