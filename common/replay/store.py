"""Durable storage of the arranger: a snapshot plus an append-only log of the segments stored since.

A segment is acknowledged to its collector only once it is in the log and the log is flushed and synced,
so a `kill -9` loses nothing that was acknowledged; the collector resends the rest. Snapshots are written
to a temporary file and renamed into place (a crash mid-write leaves the previous one), then a new log
generation starts and the old log is removed. On start: load the snapshot, then re-read the log.

Files in the arranger's directory:
  snapshot.npz        replay arrays, priorities, limiter counts and collectors' sequence numbers
  segments-<gen>.log  records of (4-byte little-endian length, segment bytes as received)
"""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np

_LENGTH = struct.Struct("<I")


def write_record(f, payload: bytes) -> None:
    """Appends one length-prefixed record (the format of segment logs and datasets)."""
    f.write(_LENGTH.pack(len(payload)))
    f.write(payload)


def read_records(path: Path) -> tuple[list[bytes], int]:
    """Returns the complete records of a file and the byte length they cover (a cut last one is left out)."""
    data = Path(path).read_bytes()
    out, offset = [], 0
    while offset + _LENGTH.size <= len(data):
        (length,) = _LENGTH.unpack_from(data, offset)
        if offset + _LENGTH.size + length > len(data):
            break
        out.append(data[offset + _LENGTH.size: offset + _LENGTH.size + length])
        offset += _LENGTH.size + length
    return out, offset


class StoreError(RuntimeError):
    """An arranger snapshot cannot be read; the message says which file and why (what to do about
    it is the reader's to say: the arranger says to move it away)."""


def read_snapshot(path: Path) -> dict:
    """Returns a snapshot's arrays by name, with its metadata parsed under "meta"; changes nothing on disk
    (offline tools read a run's replay through it). Raises StoreError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as data:
            snapshot = {name: data[name] for name in data.files}
        snapshot["meta"] = json.loads(str(snapshot["meta"]))
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
        raise StoreError(f"{path}: not a readable arranger snapshot ({exc})") from None
    return snapshot


class ArrangerStore:
    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.generation = 0
        self._log = None

    @property
    def snapshot_path(self) -> Path:
        return self.dir / "snapshot.npz"

    def _log_path(self, generation: int) -> Path:
        return self.dir / f"segments-{generation}.log"

    def load(self) -> tuple[dict | None, list[bytes]]:
        """Returns (the snapshot's arrays and metadata or None, the segment payloads logged after it)."""
        snapshot = None
        if self.snapshot_path.exists():
            snapshot = read_snapshot(self.snapshot_path)
            self.generation = int(snapshot["meta"]["generation"])
        for stale in self.dir.glob("segments-*.log"):
            if stale != self._log_path(self.generation):
                stale.unlink()
        payloads = self._read_log(self._log_path(self.generation))
        self._log = self._log_path(self.generation).open("ab")
        return snapshot, payloads

    @staticmethod
    def _read_log(path: Path) -> list[bytes]:
        if not path.exists():
            return []
        out, complete = read_records(path)
        if complete < path.stat().st_size:  # a record cut by a crash: it was never acknowledged
            with path.open("r+b") as f:
                f.truncate(complete)
        return out

    def append(self, payload: bytes) -> None:
        """Appends one segment to the log (call `sync` before acknowledging it)."""
        write_record(self._log, payload)

    def sync(self) -> None:
        """Makes every appended segment durable."""
        self._log.flush()
        os.fsync(self._log.fileno())

    def snapshot(self, arrays: dict, meta: dict) -> None:
        """Writes a snapshot atomically and starts a new, empty log generation."""
        self.sync()
        meta = {**meta, "generation": self.generation + 1}
        tmp = self.dir / "snapshot.tmp.npz"
        with tmp.open("wb") as f:
            np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.snapshot_path)
        old = self._log_path(self.generation)
        self._log.close()
        self.generation += 1
        self._log = self._log_path(self.generation).open("ab")
        old.unlink(missing_ok=True)

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None
