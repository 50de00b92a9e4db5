"""The pieces of a run across hosts, on this machine: the hosts file's validation, the certificates, the
router's access control with real zenoh sessions over mutual TLS on loopback, the counting of denials from
zenoh's log lines, the systemd units' commands, and a worker that rejoins a head launched again."""

from __future__ import annotations

import json
import os
import shlex
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
import zenoh
from conftest import ROOT, quick_config_file

from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.cli import _parser
from zenzero.deploy.certs import common_name, make_for_hosts
from zenzero.deploy.denials import DenialCounter
from zenzero.deploy.hosts import HostsError, load_hosts
from zenzero.deploy.identities import Credentials
from zenzero.deploy.security import access_control, client_tls, router_tls


def _hosts(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "hosts.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


GOOD = {"head": {"name": "head", "address": "127.0.0.1", "port": 7447},
        "workers": [{"name": "w1", "collectors": 2}, {"name": "w2"}], "monitors": ["mon"],
        "security": {"tls": True, "certs": "certs"}}


def test_the_hosts_file_loads_and_says_what_is_wrong(tmp_path):
    hosts = load_hosts(_hosts(tmp_path, GOOD))
    assert hosts.endpoint == "tls/127.0.0.1:7447"
    assert [(w.name, w.collectors) for w in hosts.workers] == [("w1", 2), ("w2", 1)]
    assert hosts.certs == (tmp_path / "certs").resolve() and hosts.worker("w2").name == "w2"
    with pytest.raises(HostsError, match="no worker named 'w9'"):
        hosts.worker("w9")
    bad = [({**GOOD, "head": {"name": "head"}}, r"head\.address: missing"),
           ({**GOOD, "workers": [{"name": "w/1"}]}, r"workers\[0\]\.name"),
           ({**GOOD, "workers": [{"name": "w1", "collectors": -1}]}, r"workers\[0\]\.collectors"),
           ({**GOOD, "workers": [{"name": "head"}]}, "repeated: head"),
           ({**GOOD, "head": {**GOOD["head"], "port": 70000}}, r"head\.port"),
           ({**GOOD, "extra": 1}, "unknown key"),
           ({**GOOD, "security": {"tls": "yes"}}, r"security\.tls")]
    for data, message in bad:
        with pytest.raises(HostsError, match=message):
            load_hosts(_hosts(tmp_path, data))


def test_certificates_name_each_role_and_reuse_the_ca(tmp_path):
    hosts = load_hosts(_hosts(tmp_path, GOOD))
    dirs = make_for_hosts(hosts)
    assert [d.name for d in dirs] == ["head", "w1", "w2", "mon"]
    assert common_name(hosts.certs / "w1" / "collector.pem") == "collector@w1"
    assert common_name(hosts.certs / "head" / "learner.pem") == "learner"
    assert common_name(hosts.certs / "mon" / "monitor.pem") == "monitor@mon"
    assert stat.S_IMODE(os.stat(hosts.certs / "w1" / "collector.key").st_mode) == 0o600
    assert not (hosts.certs / "w1" / "ca.key").exists()  # the CA's key stays in certs/ca/
    ca = (hosts.certs / "ca" / "ca.pem").read_bytes()
    make_for_hosts(hosts)
    assert (hosts.certs / "ca" / "ca.pem").read_bytes() == ca
    with pytest.raises(FileNotFoundError, match="evaluator"):
        Credentials.of(hosts.certs / "w1", "evaluator")


def _session(endpoint: str, creds: Credentials | None) -> zenoh.Session:
    return Bus.open("acl", "client", connect=[endpoint], settings=client_tls(creds) if creds else None).session


def test_the_router_lets_each_role_do_only_its_part(tmp_path):
    hosts = load_hosts(_hosts(tmp_path, GOOD))
    make_for_hosts(hosts)
    endpoint = free_tcp_endpoint().replace("tcp/", "tls/")
    head = hosts.certs / "head"
    settings = {**router_tls(Credentials.of(head, "router")),
                "access_control": access_control("acl", ["w1", "w2"], ["mon"])}
    router = Bus.open("acl", "router", listen=[endpoint], settings=settings)
    sessions = []

    def connect(directory: str, role: str) -> zenoh.Session:
        sessions.append(_session(endpoint, Credentials.of(hosts.certs / directory, role)))
        return sessions[-1]

    try:
        learner, arranger, evaluator = connect("head", "learner"), connect("head", "arranger"), connect("head",
                                                                                                        "evaluator")
        collector, monitor = connect("w1", "collector"), connect("mon", "monitor")
        fifo = zenoh.handlers.FifoChannel
        heard = {name: s.declare_subscriber("zenzero/acl/weights", fifo(100))
                 for name, s in (("collector", collector), ("evaluator", evaluator), ("monitor", monitor))}
        segments = arranger.declare_subscriber("zenzero/acl/segment/*", fifo(100))
        real_batch = arranger.declare_queryable("zenzero/acl/batch", fifo(16))
        fake_batch = collector.declare_queryable("zenzero/acl/batch", fifo(16))
        time.sleep(1.0)
        learner.put("zenzero/acl/weights", b"learner")
        for forger in (collector, monitor, arranger):
            forger.put("zenzero/acl/weights", b"forged")
        collector.put("zenzero/acl/segment/w1-0", b"mine")
        collector.put("zenzero/acl/segment/w2-0", b"another host's")
        replies = learner.get("zenzero/acl/batch", fifo(16), timeout=2.0)
        time.sleep(0.3)
        assert real_batch.try_recv() is not None  # the arranger is asked
        assert fake_batch.try_recv() is None      # the collector's queryable never is
        for _ in replies:
            pass
        time.sleep(0.5)

        def drain(sub) -> list[bytes]:
            out = []
            while (sample := sub.try_recv()) is not None:
                out.append(sample.payload.to_bytes())
            return out

        # the collector's, the monitor's and the arranger's puts on weights stopped at the router (a session's
        # own subscribers still hear its puts: that delivery never leaves the process)
        assert drain(heard["evaluator"]) == [b"learner"]
        assert b"learner" in drain(heard["monitor"]) and b"learner" in drain(heard["collector"])
        assert drain(segments) == [b"mine"]
        # no certificate of the run's CA: no session
        with pytest.raises(zenoh.ZError):
            _session(endpoint, None)
        with pytest.raises(zenoh.ZError):
            Bus.open("acl", "client", connect=[endpoint.replace("tls/", "tcp/")])
    finally:
        for s in sessions:
            s.close()
        router.close()


# zenoh's access-control log lines as 1.10.2 writes them (ANSI colours, thread ids, the subject in full)
_CACHE = ("2026-12-17T00:02:38.967803Z TRACE rx-0 ThreadId(08) zenoh::net::routing::interceptor::access_control: "
          "ACL (ingress): caching permissions for `zenzero/r/weights` ...")
_ACTION = ("2026-12-17T00:02:38.967803Z TRACE rx-0 ThreadId(08) zenoh::net::routing::interceptor::access_control: "
           "a1 on Interface(lo)+CertCommonName(collector@w1)+Transport(Tls)+a1 is unauthorized to {} (ingress) on "
           "zenzero/r/weights")
_CACHED = ("\x1b[2m2026-12-17T00:02:39Z\x1b[0m \x1b[35mTRACE\x1b[0m rx-1 ThreadId(09) \x1b[2mzenoh::net::routing::"
           "interceptor::access_control\x1b[0m: Using cached result: a1 is unauthorized to Put (ingress) on "
           "zenzero/r/weights")


def test_denials_are_counted_from_zenohs_log_but_not_its_cache_lines():
    counter = DenialCounter(prefix="zenzero/r/")
    kinds = ["Query", "Reply", "Put", "Delete", "Declare/Undeclare Subscriber", "Declare/Undeclare Queryable",
             "Declare/Undeclare Liveliness Token", "Liveliness Query", "Declare Liveliness Subscriber"]
    counter.feed(_CACHE)
    for kind in kinds:  # the nine decisions of a cache: about nothing sent yet
        counter.feed(_ACTION.format(kind))
    assert counter.metrics() == {"acl_denied": 0}
    counter.feed(_ACTION.format("Put"))  # a put on a key nobody declared: decided on the spot
    counter.feed(_CACHED)
    counter.feed(_CACHED)
    counter.feed(_ACTION.format("Declare Queryable").replace("weights", "batch"))
    counter.feed(_ACTION.format("Put").replace("(ingress)", "(egress)"))  # what the router withholds from a peer
    assert counter.metrics() == {"acl_denied": 4, "acl_denied/put/weights": 3, "acl_denied/declare_queryable/batch": 1}


@pytest.mark.parametrize("unit", ["zenzero-head.service", "zenzero-worker.service"])
def test_the_systemd_units_run_valid_zenzero_commands(unit):
    env = dict(line.split("=", 1) for line in (ROOT / "deploy" / "systemd" / "zenzero.env").read_text().splitlines()
               if line and not line.startswith("#"))
    text = (ROOT / "deploy" / "systemd" / unit).read_text()
    command = next(line.split("=", 1)[1] for line in text.splitlines() if line.startswith("ExecStart="))
    for key, value in env.items():
        command = command.replace("${" + key + "}", shlex.quote(value) if value else "''")
    argv = shlex.split(command)
    assert argv[0].endswith("/zenzero")
    args = _parser().parse_args(argv[1:])
    assert args.command == "launch" and args.hosts == "deploy/hosts.yaml"
    assert args.role == ("head" if "head" in unit else "worker")
    assert "EnvironmentFile=/etc/zenzero/zenzero.env" in text and "[Install]" in text


def test_a_worker_rejoins_a_head_launched_again(tmp_path):
    endpoint = free_tcp_endpoint()
    port = int(endpoint.rsplit(":", 1)[1])
    hosts_file = _hosts(tmp_path, {"head": {"name": "head", "address": "127.0.0.1", "port": port},
                                   "workers": [{"name": "w1", "collectors": 1}], "security": {"tls": False}})
    config = quick_config_file(tmp_path, f"rejoin-{os.getpid()}", endpoint, [
        "learner.max_steps=30", "run.max_wall_s=120", "run.goal_return=1000", "run.final_eval_timeout_s=0",
        f"run.runs_dir={tmp_path / 'runs'}"])
    zenzero = [sys.executable, "-m", "zenzero.cli", "launch", str(config), "--hosts", str(hosts_file)]
    worker = subprocess.Popen([*zenzero, "--role", "worker", "--host", "w1"], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    try:
        for launch in range(2):  # the worker waits for the first head, then for the second
            head = subprocess.run([*zenzero, "--role", "head"], capture_output=True, text=True, timeout=180)
            assert head.returncode == 0 and "stopping: learner finished" in head.stdout, head.stdout + head.stderr
            run_dir = Path(head.stdout.split("run directory: ")[1].split()[0])
            stored = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
            assert any(k.startswith("stored_seq/w1-0#") for r in stored if r["service"] == "arranger" for k in r), \
                f"launch {launch}: no segment of the worker's collector was stored"
    finally:
        worker.send_signal(signal.SIGTERM)
        out, _ = worker.communicate(timeout=60)
    assert worker.returncode == 0, out
    assert out.count("started w1-0") >= 2 and "worker w1 stopped (SIGTERM)" in out, out
