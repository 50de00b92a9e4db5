"""Counting what the router's access control denied.

zenoh reports its access-control decisions only in its own log (at trace level, under
`zenoh::net::routing::interceptor::access_control`), which it writes to stdout, so the head's launcher turns
that one log target on and reads its own stdout through a pipe: decision lines are counted, everything else
goes on to the real stdout. Only ingress denials count (what a peer tried to do); the lines zenoh writes
when it caches the permissions of a new key expression (nine at a time, one per message kind) are
decisions about nothing sent yet and are skipped.
"""

from __future__ import annotations

import os
import re
import sys
import threading
from collections import Counter

ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
LOG_FILTER = f"error,{ACL_TARGET}=trace"
CACHE_BLOCK = 9  # the message kinds whose permissions zenoh caches together
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_DECISION = re.compile(r"is (unauthorized|authorized) to (.+?) \((ingress|egress)\) on (\S*)")


class DenialCounter:
    """Counts ingress denials by (message kind, key expression) from zenoh's access-control log lines."""

    def __init__(self, prefix: str = ""):
        self.prefix = prefix  # stripped from key expressions (zenzero/<run>/)
        self.denied: Counter = Counter()
        self._caching: dict[str, int] = {}  # thread -> cache lines still to skip
        self._lock = threading.Lock()

    def feed(self, line: str) -> None:
        """Reads one log line of the access-control target."""
        line = _ANSI.sub("", line)
        thread = m.group(1) if (m := _THREAD.search(line)) else ""
        if "caching permissions for" in line:
            self._caching[thread] = CACHE_BLOCK
            return
        decision = _DECISION.search(line)
        if decision is None:
            return
        if "Using cached result" not in line and self._caching.get(thread, 0) > 0:
            self._caching[thread] -= 1
            return
        self._caching[thread] = 0
        verdict, kind, flow, key = decision.groups()
        if verdict == "unauthorized" and flow == "ingress":
            if key.startswith(self.prefix):
                key = key[len(self.prefix):]
            kind = kind.replace("Declare/Undeclare ", "Declare ").lower().replace(" ", "_")
            with self._lock:
                self.denied[(kind, key)] += 1

    def metrics(self) -> dict[str, int]:
        """Returns `acl_denied` (all) and `acl_denied/<kind>/<key>` counts."""
        with self._lock:
            out = {f"acl_denied/{kind}/{key}": n for (kind, key), n in self.denied.items()}
            out["acl_denied"] = sum(self.denied.values())
        return out


class OutputTap:
    """Reads this process's stdout (fd 1, where zenoh's log writes) through a pipe: lines of the access-control
    target go to `on_acl_line`, the rest to the real stdout. `close` puts stdout back."""

    def __init__(self, on_acl_line, fd: int = 1):
        self.on_acl_line = on_acl_line
        self.fd = fd
        self.saved = os.dup(fd)
        read, write = os.pipe()
        os.dup2(write, fd)
        os.close(write)
        self._read = read
        self._thread = threading.Thread(target=self._pump, name="stderr-tap", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        # this thread must never stop reading: a full pipe would block every writer, zenoh's router threads too
        with os.fdopen(self._read, "rb", buffering=0) as pipe:
            pending = b""
            while chunk := pipe.read(65536):
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for raw in lines:
                    text = raw.decode(errors="replace")
                    if ACL_TARGET in text:
                        self.on_acl_line(text)
                    else:
                        self._forward(raw + b"\n")
            if pending:
                self._forward(pending)

    def _forward(self, data: bytes) -> None:
        try:
            os.write(self.saved, data)
        except OSError:
            pass  # the real stdout is gone (a closed pipe): what is printed is lost, the run goes on

    def close(self) -> None:
        sys.stdout.flush()
        os.dup2(self.saved, self.fd)  # the pipe's last writer closes: the pump reads what is left and ends
        self._thread.join(timeout=5.0)
