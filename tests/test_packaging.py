"""The package as a user gets it: a wheel built from the repository's files installs every module, and the
layers of common/ import only downwards."""

from __future__ import annotations

import ast
import json
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

from conftest import ROOT

# common/'s sub-packages from the bottom up; a module may import its own layer and the ones below
LAYERS = [
    {"specs"},  # the run's data contract: numpy only
    {"config"},
    {"games"},
    {"envs"},
    {"models"},
    {"search"},
    {"bus"},
    {"replay", "learning", "acting"},
    {"algorithms"},  # the table of algorithms, over acting and learning
    {"deploy"},
    {"testing", "tools"},
    {"cli", "local", "services"},  # the entry points: the command, the services, the in-process wiring
]


def _source_modules() -> dict[str, Path]:
    """Returns every module of the source tree by the name it installs under."""
    modules = {}
    for root, name in ((ROOT / "common", "zenzero"), (ROOT / "services", "zenzero.services")):
        for path in root.rglob("*.py"):
            parts = path.relative_to(root).with_suffix("").parts
            parts = parts[:-1] if parts[-1] == "__init__" else parts
            modules[".".join((name, *parts))] = path
    return modules


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return -1  # zenzero itself (its __init__)
    top = parts[1]
    for i, layer in enumerate(LAYERS):
        if top in layer:
            return i
    raise AssertionError(f"{module}: its package {top!r} is in no layer of this test; add it to LAYERS")


def test_a_lower_layer_never_imports_a_higher_one():
    wrong = []
    for module, path in _source_modules().items():
        mine = _layer(module)
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for name in names:
                if name.startswith("zenzero.") and _layer(name) > mine:
                    wrong.append(f"{module} (layer {mine}) imports {name} (layer {_layer(name)})")
    assert not wrong, "\n".join(wrong)


IMPORT_ALL = """
import importlib, json, pkgutil, sys
import zenzero
names = sorted(m.name for m in pkgutil.walk_packages(zenzero.__path__, "zenzero."))
failed = {}
for name in names:
    try:
        importlib.import_module(name)
    except Exception as exc:
        failed[name] = f"{type(exc).__name__}: {exc}"
import zenzero.search._core
print(json.dumps({"modules": names, "failed": failed, "file": zenzero.__file__}))
"""


def test_the_wheel_installs_and_imports_every_module(tmp_path):
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    source = tmp_path / "source"  # what a clone of the repository holds, nothing built
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            (source / name).write_bytes((ROOT / name).read_bytes())
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path / "dist"), str(source)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("zenzero-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True,
                   capture_output=True)
    # the dependencies come from this environment's site-packages; zenzero only from the wheel (this
    # environment's editable install is a .pth hook, which a PYTHONPATH entry does not run)
    deps = [p for p in (*site.getsitepackages(), sysconfig.get_paths()["purelib"]) if Path(p).is_dir()]
    done = subprocess.run([str(python), "-c", IMPORT_ALL], capture_output=True, text=True, cwd=tmp_path,
                          env={"PYTHONPATH": ":".join(deps), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert str(venv) in report["file"], report["file"]
    assert report["failed"] == {}
    assert set(report["modules"]) >= set(_source_modules()) - {"zenzero"}, \
        sorted(set(_source_modules()) - set(report["modules"]) - {"zenzero"})
