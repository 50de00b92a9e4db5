"""docs/extending.md's examples run as written: a network, an environment, a loss term, a search variant."""

from __future__ import annotations

import re

from conftest import ROOT

from zenzero.models.registry import NETWORKS


def test_the_examples_of_docs_extending_run_in_order(monkeypatch):
    text = (ROOT / "docs" / "extending.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 5, "one example per section: network, environment, loss term, search variant, local run"
    monkeypatch.chdir(ROOT)  # the examples read configs/ from the repository's root
    monkeypatch.setattr("zenzero.models.registry.NETWORKS", dict(NETWORKS))  # the example registers a network
    namespace: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/extending.md, example {i + 1}", "exec"), namespace)
