"""Every script under bench/ answers `--help` (cleanrl's cheap subprocess smoke run of each entry point), so that
one whose imports, paths or arguments broke does not rot unseen until someone runs it for hours."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

# a script is a file with a main guard; the others are modules its siblings import (bench/perf/bench_env.py)
SCRIPTS = sorted(path.relative_to(ROOT).as_posix() for path in (ROOT / "bench").rglob("*.py")
                 if 'if __name__ == "__main__":' in path.read_text())


def test_the_bench_has_scripts():
    assert len(SCRIPTS) > 10, SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_bench_script_prints_its_usage(script):
    done = subprocess.run([sys.executable, script, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: "), done.stdout[:500]
