"""Who is who on a multi-host run's bus: the identities of the roles (the common names of their certificates,
which the router's access control sees) and the files that prove them (`Credentials`).

zenzero.deploy.certs makes the files for these identities; zenzero.deploy.security says what each may do
and turns the files into zenoh's TLS settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

CA_CERT = "ca.pem"
HEAD_SERVICES = ("arranger", "learner", "evaluator", "reanalyzer")
ROUTER = "router"


def collector_identity(host: str) -> str:
    """Returns the certificate common name of the collectors of `host`."""
    return f"collector@{host}"


def monitor_identity(name: str) -> str:
    return f"monitor@{name}"


@dataclass(frozen=True)
class Credentials:
    """The files of one role on one host: the CA's certificate (to check the other side) and the role's key
    and certificate (to prove who it is)."""

    ca: Path
    certificate: Path
    key: Path

    @classmethod
    def of(cls, directory: str | Path, role: str) -> "Credentials":
        """Returns the credentials of `role` in a host's directory; raises FileNotFoundError naming what lacks."""
        directory = Path(directory)
        found = cls(directory / CA_CERT, directory / f"{role}.pem", directory / f"{role}.key")
        missing = [str(p) for p in (found.ca, found.certificate, found.key) if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"credentials of {role!r}: missing {', '.join(missing)} (make them with "
                                    "`python deploy/make_certs.py --hosts HOSTS_FILE`)")
        return found
