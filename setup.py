"""Builds the C++ search core (zenzero.search._core) and finds the packages; the rest is in pyproject.toml.

The repository keeps common/ and services/ at its top level; they install as `zenzero` and
`zenzero.services`, so that nothing called `common` or `services` lands in site-packages. Every folder
with an `__init__.py` under them is a package: the list is found, never kept by hand (a test builds the
wheel and imports every module from it).
"""

from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension
from setuptools import find_packages, setup

ROOTS = {"zenzero": "common", "zenzero.services": "services"}


def packages() -> list[str]:
    """Returns every package under the roots, named as it installs."""
    found = []
    for name, folder in ROOTS.items():
        found.append(name)
        found += [f"{name}.{sub}" for sub in find_packages(where=folder)]
    return sorted(set(found))


setup(
    package_dir=ROOTS,
    packages=packages(),
    ext_modules=[
        Pybind11Extension(
            "zenzero.search._core",
            ["common/search/core/bindings.cpp"],
            include_dirs=["common/search/core"],
            cxx_std=17,
            # no FMA contraction: the Python reference must be able to match the arithmetic exactly
            extra_compile_args=["-O3", "-ffp-contract=off"],
            depends=[str(p) for p in Path("common/search/core").glob("*.h")],
        ),
    ],
)
