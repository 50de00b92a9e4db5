"""docs/config.md is what `python -m zenzero.config.docs` generates from the config dataclasses."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing

from conftest import ROOT

from zenzero.config import Config
from zenzero.config.docs import REGENERATE, allowed, field_groups, generate, section_text

CONFIG_MD = ROOT / "docs" / "config.md"


def test_committed_config_reference_is_up_to_date():
    assert CONFIG_MD.exists(), f"docs/config.md is missing; generate it: {REGENERATE}"
    assert CONFIG_MD.read_text() == generate(), (
        f"docs/config.md differs from the config dataclasses in common/config/schema.py; regenerate it: {REGENERATE}")


def test_every_field_is_documented_with_its_default_and_range():
    text = generate()
    hints = typing.get_type_hints(Config)
    for section in dataclasses.fields(Config):
        cls = hints[section.name]
        assert f"## `{section.name}`" in text
        assert section_text(cls) and section_text(cls) in text, f"{cls.__name__} has no docstring of its own"
        for f in dataclasses.fields(cls):
            row = next((line for line in text.splitlines() if line.startswith(f"| `{section.name}.{f.name}` |")),
                       None)
            assert row is not None, f"{section.name}.{f.name} is not in the reference"
            assert f.metadata["doc"].replace("<", "\\<").replace("|", "\\|") in row
            assert allowed(f.metadata).replace("<", "\\<") in row


def test_ranges_and_groups_are_read_from_the_options():
    assert allowed({"min": 0.0, "max": 1.0}) == "0 to 1"
    assert allowed({"min": 0.0, "min_exclusive": True}) == "> 0"
    assert allowed({"choices": ("client", "peer")}) == "`client`, `peer`"
    from zenzero.config import RunConfig

    groups = field_groups(RunConfig)
    assert groups["name"] == "identity and goal" and groups["collectors"] == "what the launcher starts on one machine"


def test_the_module_prints_the_reference():
    done = subprocess.run([sys.executable, "-m", "zenzero.config.docs"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == generate()
