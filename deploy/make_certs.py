#!/usr/bin/env python3
"""Makes the certificates of a multi-host run: `python deploy/make_certs.py --hosts deploy/hosts.yaml`.

Writes a CA into `<certs>/ca/` (keep it on this machine: its key signs) and one directory per host and
monitor, `<certs>/<name>/`, to copy onto that host. Run it again after adding a host: the CA is reused.
"""

import argparse
import sys

from zenzero.deploy.certs import make_for_hosts
from zenzero.deploy.hosts import HostsError, load_hosts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hosts", default="deploy/hosts.yaml", help="the hosts file (default: deploy/hosts.yaml)")
    args = parser.parse_args()
    try:
        hosts = load_hosts(args.hosts)
    except HostsError as exc:
        print(f"make_certs: {exc}", file=sys.stderr)
        return 2
    for directory in make_for_hosts(hosts):
        print(f"{directory}  -> copy to host {directory.name}")
    print(f"{hosts.certs / 'ca'}  (the CA: stays here)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
