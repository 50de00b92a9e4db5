"""Builds the C++ search core (zenzero.search._core); everything else is in pyproject.toml."""

from pybind11.setup_helpers import Pybind11Extension
from setuptools import setup

setup(ext_modules=[
    Pybind11Extension(
        "zenzero.search._core",
        ["common/search/core/bindings.cpp"],
        include_dirs=["common/search/core"],
        cxx_std=17,
        # no FMA contraction: the Python reference must be able to match the arithmetic exactly
        extra_compile_args=["-O3", "-ffp-contract=off"],
        depends=["common/search/core/tree.h", "common/search/core/batch.h"],
    ),
])
