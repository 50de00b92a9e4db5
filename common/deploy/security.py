"""Who may do what on a multi-host run's bus: the zenoh settings of mutual TLS, and the router's access
control, which denies by default.

Every service connects to the router with a certificate of its role (zenzero.deploy.certs makes them for
the identities of zenzero.deploy.identities); the router reads the certificate's common name and applies
the rules of that identity:

| identity | may |
| --- | --- |
| `collector@<host>` | publish `segment/<host>-*`; hear its acks, `limiter`, `weights`; query `weights/latest` |
| `arranger` | hear `segment/*`, `priorities`, `reanalyze/result`, `weights`; publish `segment-ack/*`, `limiter`; |
|            | answer `batch`, `reanalyze/job`; query `weights/latest` |
| `learner` | publish `weights`, `priorities`; answer `weights/latest`; query `batch` |
| `evaluator` | hear `weights`; query `weights/latest` |
| `reanalyzer` | hear `weights`; query `reanalyze/job`, `weights/latest`; publish `reanalyze/result` |
| `monitor@<name>` | only listen: subscribe to every topic and follow the members |

Every service also publishes its own `metrics/<service>/<id>`, hears `control`, declares its own
membership `alive/<service>/<id>` and follows the others'. `control` is published by the launcher, whose
session is the router itself (access control applies to the router's links, not to its own session).
"""

from __future__ import annotations

from dataclasses import dataclass

from zenzero.bus import topics
from zenzero.deploy.identities import HEAD_SERVICES, Credentials, collector_identity, monitor_identity


def collector_ids(host: str) -> str:
    """Returns the key-expression chunk that matches the ids of a host's collectors (`<host>-<n>`)."""
    return f"{host}-$*"


def client_tls(credentials: Credentials) -> dict:
    """Returns the zenoh config entries of a client that connects with mutual TLS."""
    return {"transport/link/tls/root_ca_certificate": str(credentials.ca),
            "transport/link/tls/connect_private_key": str(credentials.key),
            "transport/link/tls/connect_certificate": str(credentials.certificate),
            "transport/link/tls/enable_mtls": True}


def client_settings(certs: str | None, role: str) -> dict | None:
    """Returns the zenoh settings of a client with the credentials of `role` in the directory `certs` (None:
    plain TCP, no settings); raises FileNotFoundError naming what is missing."""
    return None if certs is None else client_tls(Credentials.of(certs, role))


def router_tls(credentials: Credentials) -> dict:
    """Returns the zenoh config entries of a router that accepts only clients with a certificate of its CA."""
    return {"transport/link/tls/root_ca_certificate": str(credentials.ca),
            "transport/link/tls/listen_private_key": str(credentials.key),
            "transport/link/tls/listen_certificate": str(credentials.certificate),
            "transport/link/tls/enable_mtls": True}


@dataclass
class _Grants:
    """The rules of one identity, as (flow, message kind) -> key expressions."""

    prefix: str
    allowed: dict

    def add(self, flow: str, message: str, *keys: str) -> None:
        self.allowed.setdefault((flow, message), []).extend(f"{self.prefix}/{k}" for k in keys)

    # what each way of using a topic needs at the router, both from the peer (ingress) and to it (egress); the
    # declarations of subscribers and queryables reach every member (see `member`)
    def publishes(self, *keys: str) -> None:
        self.add("ingress", "put", *keys)

    def subscribes(self, *keys: str) -> None:
        self.add("ingress", "declare_subscriber", *keys)
        self.add("egress", "put", *keys)

    def queries(self, *keys: str) -> None:
        self.add("ingress", "query", *keys)
        self.add("egress", "reply", *keys)

    def answers(self, *keys: str) -> None:
        self.add("ingress", "declare_queryable", *keys)
        self.add("ingress", "reply", *keys)
        self.add("egress", "query", *keys)

    def member(self, service: str, ids: str) -> None:
        """A service's membership, control and metrics; and which subscribers and queryables exist (a publisher
        sends only where it knows of a subscriber, and its own key may be narrower than theirs: `segment/w-0`
        under `segment/*`)."""
        self.add("egress", "declare_subscriber", "**")
        self.add("egress", "declare_queryable", "**")
        self.add("ingress", "liveliness_token", f"{topics.ALIVE}/{service}/{ids}")
        self.add("ingress", "liveliness_query", f"{topics.ALIVE}/**")
        self.add("ingress", "declare_liveliness_subscriber", f"{topics.ALIVE}/**")
        self.add("egress", "liveliness_token", f"{topics.ALIVE}/**")
        self.add("egress", "reply", f"{topics.ALIVE}/**")
        self.subscribes(topics.CONTROL)
        self.publishes(f"{topics.METRICS}/{service}/{ids}")


def _service_grants(prefix: str, service: str, ids: str) -> _Grants:
    g = _Grants(prefix, {})
    g.member(service, ids)
    if service == "collector":
        g.publishes(f"{topics.SEGMENT}/{ids}")
        g.subscribes(f"{topics.SEGMENT_ACK}/{ids}", topics.LIMITER, topics.WEIGHTS)
        g.queries(topics.WEIGHTS_LATEST)
    elif service == "arranger":
        g.subscribes(f"{topics.SEGMENT}/*", topics.PRIORITIES, topics.REANALYZE_RESULT, topics.WEIGHTS)
        g.publishes(f"{topics.SEGMENT_ACK}/*", topics.LIMITER)
        g.answers(topics.BATCH, topics.REANALYZE_JOB)
        g.queries(topics.WEIGHTS_LATEST)
    elif service == "learner":
        g.publishes(topics.WEIGHTS, topics.PRIORITIES)
        g.answers(topics.WEIGHTS_LATEST)
        g.queries(topics.BATCH)
    elif service == "evaluator":
        g.subscribes(topics.WEIGHTS)
        g.queries(topics.WEIGHTS_LATEST)
    elif service == "reanalyzer":
        g.subscribes(topics.WEIGHTS)
        g.queries(topics.REANALYZE_JOB, topics.WEIGHTS_LATEST)
        g.publishes(topics.REANALYZE_RESULT)
    else:
        raise ValueError(f"no access rules for service {service!r}")
    return g


def _monitor_grants() -> _Grants:
    g = _Grants("zenzero", {})
    g.subscribes("**")
    g.add("ingress", "liveliness_query", "**")
    g.add("ingress", "declare_liveliness_subscriber", "**")
    g.add("egress", "liveliness_token", "**")
    g.add("egress", "reply", "**")
    return g


def access_control(run: str, collector_hosts: list[str], monitors: list[str]) -> dict:
    """Returns zenoh's `access_control` settings for a run: deny by default, and for each identity
    (HEAD_SERVICES, the collectors of each host, the monitors) only what its role needs."""
    prefix = f"zenzero/{run}"
    identities: dict[str, _Grants] = {s: _service_grants(prefix, s, "*") for s in HEAD_SERVICES}
    for host in collector_hosts:
        identities[collector_identity(host)] = _service_grants(prefix, "collector", collector_ids(host))
    for name in monitors:
        identities[monitor_identity(name)] = _monitor_grants()
    rules, subjects, policies = [], [], []
    for n, (identity, grants) in enumerate(identities.items()):
        ids = []
        for (flow, message), keys in grants.allowed.items():
            rule_id = f"r{n}-{flow}-{message}"
            rules.append({"id": rule_id, "permission": "allow", "flows": [flow], "messages": [message],
                          "key_exprs": sorted(set(keys))})
            ids.append(rule_id)
        subjects.append({"id": f"s{n}", "cert_common_names": [identity]})
        policies.append({"id": f"p{n}", "rules": ids, "subjects": [f"s{n}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}

