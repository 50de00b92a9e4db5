"""`zenzero launch`: one run on one machine.

Starts a zenoh router in this process on loopback, then the arranger, learner, collectors and
evaluator as separate OS processes; writes the run directory (config, per-service logs, metrics as
JSON lines, summary, final weights from the learner); shows progress; restarts a service that dies (under
the run's restart policy); and stops every process it started on Ctrl-C, SIGTERM or SIGHUP, when a service
keeps crashing, or when the evaluator reaches the goal.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections import deque
from pathlib import Path

import yaml
import zenoh

from zenzero.acting.exploration import unreached_temperatures
from zenzero.bus import topics
from zenzero.bus.messages import Control, MessageError, Metrics, decode_message
from zenzero.bus.runtime import HOST, LAUNCHER, Timer
from zenzero.bus.session import Bus, endpoint_is_open
from zenzero.config import Config
from zenzero.tools.run_log import EnvSteps, RunLog

STOP_GRACE_S = 15.0


@dataclasses.dataclass
class Child:
    name: str
    service: str
    process: subprocess.Popen
    log_path: Path
    command: list[str] = dataclasses.field(default_factory=list)
    restarts: list[float] = dataclasses.field(default_factory=list)  # when it was restarted (monotonic)
    restart_at: float | None = None  # a restart is due then (it died)
    started_at: float = dataclasses.field(default_factory=time.monotonic)

    def restart(self) -> None:
        """Starts the same command again (a service resumes from the run directory's checkpoints)."""
        with self.log_path.open("a") as log:
            self.process = _popen(self.command, log)
        self.restarts.append(time.monotonic())
        self.started_at = time.monotonic()
        self.restart_at = None


# exit statuses after which a service is not restarted: 0 it finished, 2 its setup is wrong (config, checkpoint)
NOT_RESTARTED = (0, 2)
MAX_BACKOFF_S = 30.0
STABLE_S = 60.0  # a service that ran this long before it died is restarted after the first backoff again


def _return_text(value: float) -> str:
    """An eval return as the launcher prints it: one decimal, or three significant digits below 10 (so that
    MiniGrid's 0.967 does not read 1.0)."""
    return f"{value:.1f}" if abs(value) >= 10 else f"{value:.3g}"


@dataclasses.dataclass
class Progress:
    """What the launcher knows of the run from the metrics topic."""

    started: float
    steps: EnvSteps
    learner_step: int = 0
    learner_version: int | None = None
    learner_rate: float = 0.0
    replay_positions: int = 0
    replay_ratio: float = 0.0      # sampled positions per collected env step, measured by the arranger
    eval_return: float | None = None
    eval_version: int | None = None
    eval_round_s: float = 0.0      # the longest evaluation round so far (the final evaluation's wait)
    collector_versions: dict = dataclasses.field(default_factory=dict)
    restarts: int = 0
    goal_reached_at: dict | None = None
    best_eval: dict | None = None  # this session's highest eval return: its weights are weights_best.pt's
    history: deque = dataclasses.field(default_factory=lambda: deque(maxlen=2))

    @property
    def env_steps(self) -> int:
        return self.steps.total

    def update(self, m: Metrics) -> None:
        v = m.values
        if m.service == "collector" and "env_steps" in v:
            self.collector_versions[m.sender] = v.get("model_version", 0)
        elif m.service == "learner" and "learner_step" in v:
            self.learner_step = int(v["learner_step"])
            self.learner_version = int(v.get("weights_version", -1))
            self.learner_rate = float(v.get("steps_per_s", self.learner_rate))
        elif m.service == "arranger":
            self.replay_positions = int(v.get("replay_positions", 0))
            self.replay_ratio = float(v.get("limiter/ratio", self.replay_ratio))
        elif m.service == "evaluator" and "eval_return_mean" in v:
            self.eval_return, self.eval_version = float(v["eval_return_mean"]), int(v.get("model_version", 0))
            self.eval_round_s = max(self.eval_round_s, float(v.get("eval_round_s", 0.0)))
            if self.best_eval is None or self.eval_return > self.best_eval["eval_return"]:
                self.best_eval = {"eval_return": self.eval_return, "weights_version": self.eval_version,
                                  "learner_step": int(v.get("learner_step", 0)),
                                  "weights_env_steps": self.steps.at_version(self.eval_version)}

    def final_eval_wait_s(self, floor_s: float) -> float:
        """Returns how long to wait for the final weights' evaluation: `floor_s`, or twice the longest round so
        far if that is longer (rounds grow as the agent's episodes do: 2048, LunarLander)."""
        return max(floor_s, 2.0 * self.eval_round_s)

    def line(self) -> str:
        now = time.monotonic()
        self.history.append((now, self.env_steps))
        rate = 0.0
        if len(self.history) == 2 and self.history[1][0] > self.history[0][0]:
            rate = (self.history[1][1] - self.history[0][1]) / (self.history[1][0] - self.history[0][0])
        evaluation = ("-" if self.eval_return is None
                      else f"{_return_text(self.eval_return)} (weights v{self.eval_version})")
        restarts = f" | restarts {self.restarts}" if self.restarts else ""
        return (f"[{now - self.started:6.0f} s] env steps {self.env_steps:,} ({rate:,.0f}/s) | "
                f"learner step {self.learner_step:,} ({self.learner_rate:.1f}/s) | "
                f"replay {self.replay_positions:,} (ratio {self.replay_ratio:.1f}) | eval return {evaluation}"
                f"{restarts}")


def _run_dir(config: Config) -> Path:
    base = Path(config.run.runs_dir) / f"{config.run.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    (path / "logs").mkdir(parents=True)
    return path


def _read_summary(run_dir: Path) -> dict:
    """Returns the summary.json of an earlier session of a run, or {} when it has none (it was killed)."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    return summary if isinstance(summary, dict) else {}


def _tail(path: Path, lines: int = 25) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


@dataclasses.dataclass(frozen=True)
class Placement:
    """Where this launch's router listens and how its services reach it: on one machine, `bus.router` on
    loopback; on the head of a hosts file, the head's address with TLS credentials (zenzero.tools.hosts_launch)."""

    listen: str                        # the router's endpoint
    connect: str                       # the endpoint the services connect to
    collector_ids: tuple[str, ...]     # the collectors started here
    router_settings: dict | None = None  # zenoh settings of the router (TLS, access control)
    certs: Path | None = None          # the services' credentials (--certs), None: plain TCP

    @classmethod
    def local(cls, config: Config) -> "Placement":
        return cls(config.bus.router, config.bus.router, tuple(f"collector-{i}" for i in range(config.run.collectors)))


def plan(config: Config, collector_ids: tuple[str, ...] | None = None) -> list[tuple[str, str]]:
    """Returns the (name, service) of every process the launcher starts, in the order it starts them."""
    out = [("arranger", "arranger"), ("learner", "learner")]
    if collector_ids is None:
        collector_ids = Placement.local(config).collector_ids
    out += [(name, "collector") for name in collector_ids]
    if config.arranger.reanalyze_ratio > 0:
        out += [(f"reanalyzer-{i}", "reanalyzer") for i in range(config.arranger.reanalyze_workers)]
    return out + [("evaluator", "evaluator")]


def _prepare_run_dir(config: Config, config_path: str | None, resume: str | None) -> Path:
    """Returns the run directory (new, or the resumed one) with the resolved config written into it."""
    run_dir = Path(resume) if resume else _run_dir(config)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(dataclasses.asdict(config), sort_keys=False))
    if resume:
        previous = _read_summary(run_dir)
        last = previous.get("eval_return")
        last = _return_text(last) if isinstance(last, (int, float)) and not isinstance(last, bool) else "-"
        print(f"zenzero: resuming run {config.run.name} in {run_dir} (stopped at learner step "
              f"{previous.get('learner_step', '?')}, eval return {last})", flush=True)
    else:
        print(f"zenzero: run {config.run.name} in {run_dir} (config {config_path or 'defaults'})", flush=True)
    return run_dir


class Launcher:
    """One launch of a run: its router session, its service processes, its metrics and its stop."""

    def __init__(self, config: Config, run_dir: Path, bus: Bus, placement: Placement):
        self.config, self.run_dir, self.bus, self.placement = config, run_dir, bus, placement
        self.children: list[Child] = []
        self.run_log = RunLog(run_dir)
        self.progress = Progress(started=time.monotonic(), steps=self.run_log.steps)
        self.metrics = bus.session.declare_subscriber(bus.key(topics.METRICS, "**"), zenoh.handlers.FifoChannel(10_000))
        self.control = bus.publisher(topics.CONTROL, reliable=True)
        self.launcher_metrics = bus.publisher(topics.METRICS, "launcher", "launcher", reliable=False)
        # this launch's id, as a membership: services stop when they see a launch other than their first
        self.launch_id = uuid.uuid4().hex[:12]
        self.launch_token = bus.alive_token(LAUNCHER, self.launch_id)
        self.stop_requested: list[str] = []  # the signals received
        self.on_watch = lambda: None  # called in the watch loop (the head publishes its router's counts)

    def start(self) -> None:
        """Starts every service of the plan as its own process."""
        where = self.placement
        for name, service in plan(self.config, where.collector_ids):
            self.children.append(_start(name, service, self.run_dir / "config.yaml", where.connect,
                                        self.run_dir / "logs", where.certs, run_dir=self.run_dir))
        print("started " + ", ".join(f"{c.name} (pid {c.process.pid})" for c in self.children), flush=True)

    def drain_metrics(self) -> None:
        """Reads the metrics published since the last call into the progress and the run log."""
        while (sample := self.metrics.try_recv()) is not None:
            try:
                m = decode_message(sample.payload.to_bytes(), Metrics)
            except MessageError:
                continue
            self.progress.update(m)
            self.run_log.write(m.service, m.sender, m.values)

    def _goal_reached(self) -> str | None:
        p = self.progress
        goal = self.config.run.goal_return
        if goal is None or p.eval_return is None or p.eval_return < goal:
            return None
        p.goal_reached_at = {"wall_s": time.monotonic() - p.started, "env_steps": p.env_steps,
                             "learner_step": p.learner_step, "eval_return": p.eval_return,
                             "weights_version": p.eval_version, "weights_env_steps": p.steps.at_version(p.eval_version)}
        return f"goal reached: eval return {_return_text(p.eval_return)} >= {self.config.run.goal_return}"

    def _supervise(self) -> tuple[int, str] | None:
        """Restarts the services that died, under the run's restart policy; returns (exit status, why) when the
        run must stop: a service finished (status 0), cannot start (status 2), or keeps crashing."""
        run, now = self.config.run, time.monotonic()
        for child in self.children:
            rc = child.process.poll()
            if rc is None:
                continue
            if child.restart_at is not None:
                if now >= child.restart_at:
                    child.restart()
                    self.progress.restarts += 1
                    print(f"restarted {child.name} (pid {child.process.pid})", flush=True)
                    self.publish_restarts()
                continue
            if rc == 0:
                return 0, f"{child.name} finished"
            recent = [t for t in child.restarts if now - t < run.restart_window_s]
            if rc in NOT_RESTARTED or len(recent) >= run.restart_limit:
                why = ("it cannot start" if rc in NOT_RESTARTED else
                       "run.restart_limit is 0 (no restarts)" if run.restart_limit == 0 else
                       f"it crashed {len(recent) + 1} times within run.restart_window_s = {run.restart_window_s:.0f} s")
                print(f"\n{child.name} failed (status {rc}); {why}; its last log lines ({child.log_path}):\n"
                      f"{_tail(child.log_path)}\n", file=sys.stderr, flush=True)
                return 1, f"{child.name} exited with status {rc}" + ("" if rc in NOT_RESTARTED else f" ({why})")
            quick = now - child.started_at < STABLE_S  # a crash loop backs off further; a crash after a while not
            backoff = min(run.restart_backoff_s * 2 ** (len(recent) if quick else 0), MAX_BACKOFF_S)
            child.restart_at = now + backoff
            print(f"{child.name} died (status {rc}); restarting in {backoff:.1f} s (restart {len(recent) + 1} of "
                  f"{run.restart_limit} in {run.restart_window_s:.0f} s); its last log lines:\n"
                  f"{_tail(child.log_path, 5)}", file=sys.stderr, flush=True)
        return None

    def publish_restarts(self) -> None:
        """Publishes the restarts so far (the run log, `zenzero monitor` and the plots read them)."""
        values = {"restarts": self.progress.restarts,
                  **{f"restarts/{c.name}": len(c.restarts) for c in self.children}}
        self.launcher_metrics.put(Metrics(sender="launcher", service="launcher", host=HOST, values=values).to_bytes())

    def watch(self) -> tuple[int, str]:
        """Shows progress until the goal, a service's exit, a signal or the time limit; returns (exit status,
        why the run stops)."""
        run = self.config.run
        progress_line = Timer(run.progress_interval_s)
        while True:
            self.on_watch()
            self.drain_metrics()
            if (reason := self._goal_reached()) is not None:
                return 0, reason
            if (exited := self._supervise()) is not None:
                return exited
            if self.stop_requested:
                return 130, f"stopped by {self.stop_requested[0]}"
            if run.max_env_steps and self.progress.env_steps >= run.max_env_steps:
                return 0, f"run.max_env_steps = {run.max_env_steps:,} reached"
            if time.monotonic() - self.progress.started > run.max_wall_s:
                return 3, f"run.max_wall_s = {run.max_wall_s:.0f} s passed before the goal"
            if progress_line.due():
                print(self.progress.line(), flush=True)
                self.publish_restarts()
            time.sleep(0.05)

    def shutdown(self, code: int) -> None:
        """Stops the run: after a stop before the goal, the final weights' evaluation first (unless a service
        failed); then a stop to every service, and what does not stop in time is terminated."""
        if self.config.run.final_eval_timeout_s > 0 and self.progress.goal_reached_at is None and code != 1:
            _final_evaluation(self.children, self.control, self.progress, self.drain_metrics,
                              self.config.run.final_eval_timeout_s, self.stop_requested)
        self.control.put(Control(sender="launcher", command="stop").to_bytes())
        _stop_all(self.children, on_wait=self.drain_metrics)
        time.sleep(0.2)
        self.drain_metrics()
        print(self.progress.line(), flush=True)

    def close(self) -> None:
        _stop_all(self.children, grace=0.0)
        self.run_log.close()

    def write_summary(self, code: int, reason: str) -> None:
        p = self.progress
        summary = {"reason": reason, "exit_status": code, "wall_s": time.monotonic() - p.started,
                   "env_steps": p.env_steps, "learner_step": p.learner_step, "eval_return": p.eval_return,
                   "goal_return": self.config.run.goal_return, "goal_reached": p.goal_reached_at,
                   "best_eval": p.best_eval, "collector_weight_versions": p.collector_versions}
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=2))


def launch(config: Config, config_path: str | None = None, overrides: list[str] = (), resume: str | None = None,
           placement: Placement | None = None, on_router=None) -> int:
    """Runs the whole system until the goal, a crash, Ctrl-C or the time limit; returns the exit status.
    With `resume` (a stopped run's directory) the services continue from its checkpoints: the learner
    from learner/checkpoint.pt, the arranger from arranger/, and the run's logs and metrics go on.
    `placement` says where the router listens and what starts here (default: everything on bus.router);
    `on_router(bus)` returns a callable the watch loop calls while the run goes on (the head's denial counts)."""
    placement = placement or Placement.local(config)
    router = placement.listen
    if endpoint_is_open(router):
        print(f"zenzero launch: something already listens on {router} (another run?); "
              f"choose another endpoint with --set bus.router=tcp/127.0.0.1:PORT", file=sys.stderr)
        return 1
    try:
        run_dir = _prepare_run_dir(config, config_path, resume)
    except OSError as exc:
        print(f"zenzero launch: cannot write the run directory under {config.run.runs_dir!r} (run.runs_dir): "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 2
    if note := unreached_temperatures(config):
        print(f"zenzero: note: {note}", flush=True)
    try:
        bus = Bus.open(config.run.name, "router", listen=[router], multicast_scouting=config.bus.multicast_scouting,
                       settings=placement.router_settings)
    except zenoh.ZError as exc:
        print(f"zenzero launch: cannot start the router on {router}: {exc}", file=sys.stderr)
        return 1
    launcher = Launcher(config, run_dir, bus, placement)
    if on_router is not None:
        launcher.on_watch = on_router(bus)
    # a closed terminal (SIGHUP) stops the run as cleanly as Ctrl-C or SIGTERM
    previous = {s: signal.signal(s, lambda signum, _frame: launcher.stop_requested.append(signal.Signals(signum).name))
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    code, reason = 0, ""
    try:
        launcher.start()
        code, reason = launcher.watch()
        print(f"stopping: {reason}", flush=True)
        launcher.shutdown(code)
    finally:
        launcher.close()
        bus.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    launcher.write_summary(code, reason)
    best = launcher.progress.best_eval
    if best is not None and (run_dir / "weights_best.pt").exists():
        print(f"best eval return {_return_text(best['eval_return'])} (weights v{best['weights_version']}); the "
              f"evaluator keeps its best-scoring weights in {run_dir / 'weights_best.pt'}", flush=True)
    print(f"run directory: {run_dir}", flush=True)
    return code


def _final_evaluation(children: list[Child], control, progress: Progress, drain_metrics, timeout_s: float,
                      stop_requested: list) -> None:
    """Stops the learner (it saves and publishes its final weights) and the collectors, then waits until the
    evaluator has evaluated them, so that the run's last eval return is that of its checkpoint (what a resumed run
    starts from). Gives up after `timeout_s` or twice the longest evaluation round so far, whichever is longer,
    on another Ctrl-C, or when a service needed has exited."""
    learner = next((c for c in children if c.service == "learner"), None)
    evaluator = next((c for c in children if c.service == "evaluator"), None)
    if learner is None or evaluator is None or evaluator.process.poll() is not None or progress.learner_step == 0:
        return  # nothing trained yet, or nothing to evaluate with
    # (an evaluator that has not finished a first evaluation yet gets the learner's final weights too: a run
    # that ends early still ends with their evaluation)
    signals = len(stop_requested)
    timeout_s = progress.final_eval_wait_s(timeout_s)
    print(f"stopping the learner, then evaluating its final weights (up to {timeout_s:.0f} s; "
          "Ctrl-C again to skip)", flush=True)
    control.put(Control(sender="launcher", command="stop", service="learner").to_bytes())
    # the collectors stop too (their segments are acknowledged first): collecting on would only compete with
    # the evaluation for the cores, for data no learner step will use
    control.put(Control(sender="launcher", command="stop", service="collector").to_bytes())
    deadline = time.monotonic() + timeout_s
    while learner.process.poll() is None and time.monotonic() < deadline and len(stop_requested) == signals:
        drain_metrics()
        time.sleep(0.05)
    drain_metrics()
    final = progress.learner_version
    # the evaluator drops a round in progress on older weights (and its wait between rounds) for these
    control.put(Control(sender="launcher", command="evaluate-final", service="evaluator").to_bytes())
    while (time.monotonic() < deadline and len(stop_requested) == signals and evaluator.process.poll() is None
           and final is not None and (progress.eval_version is None or progress.eval_version < final)):
        drain_metrics()
        time.sleep(0.05)
    if final is not None and progress.eval_version is not None and progress.eval_version >= final:
        print(f"final weights v{final}: eval return {_return_text(progress.eval_return)}", flush=True)
    else:
        print("no evaluation of the final weights before stopping", flush=True)


def _popen(cmd: list[str], log) -> subprocess.Popen:
    # a process group of its own: Ctrl-C at a terminal (sent to the foreground group) reaches only the launcher,
    # which stops the services in order; the launcher's session all the same, so that `nice zenzero launch` lowers
    # the whole run (Linux's autogroup scheduler weighs sessions against each other: a service in a session of
    # its own would run at full weight whatever its nice value); --parent-pid: the service stops by itself if
    # the launcher dies (SIGKILL) instead of living on as an orphan
    return subprocess.Popen([*cmd, "--parent-pid", str(os.getpid())], stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, process_group=0)


def _start(name: str, service: str, config_path: Path, router: str, log_dir: Path, certs: Path | None = None,
           run_dir: Path | None = None) -> Child:
    """Starts `zenzero <service>` as a child, logging to log_dir/<name>.log (`run_dir`: its checkpoints' place)."""
    log_path = log_dir / f"{name}.log"
    cmd = [sys.executable, "-m", "zenzero.cli", service, "--config", str(config_path), "--connect", router,
           "--id", name]
    if run_dir is not None:
        cmd += ["--run-dir", str(run_dir)]
    if certs is not None:
        cmd += ["--certs", str(certs)]
    with log_path.open("a") as log:  # a resumed run's services go on writing their logs
        process = _popen(cmd, log)
    return Child(name, service, process, log_path, command=cmd)


def _stop_all(children: list[Child], grace: float = STOP_GRACE_S, on_wait=lambda: None) -> None:
    """Waits up to `grace` seconds for the services to stop, then terminates and kills what is left."""
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any(c.process.poll() is None for c in children):
        on_wait()
        time.sleep(0.1)
    for signum in (signal.SIGTERM, signal.SIGKILL):
        alive = [c for c in children if c.process.poll() is None]
        for c in alive:
            c.process.send_signal(signum)
        end = time.monotonic() + 5.0
        while time.monotonic() < end and any(c.process.poll() is None for c in alive):
            time.sleep(0.1)
