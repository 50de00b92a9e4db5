"""The config reference `docs/config.md`, generated from the config dataclasses.

    python -m zenzero.config.docs > docs/config.md

One section per field of `Config` (its dataclass's docstring is the section's text), one table row per
option: key, type, default, allowed values (from `option(..., min=, max=, choices=)`) and its doc. The
comment lines that group fields inside a dataclass (`# throughput limiter ...`) become sub-headings.
`tests/test_docs.py` fails when the committed file differs from what this prints.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import re
import sys
import typing

from zenzero.config import Config

REGENERATE = "python -m zenzero.config.docs > docs/config.md"

INTRO = f"""# Config reference

<!-- Generated from common/config/schema.py by `{REGENERATE}`; do not edit by hand. -->

A run's config is one YAML file with the sections below (see `configs/` for ready ones). Keys left out
take the defaults listed here; an unknown key, a wrong type or a value outside "allowed" stops any
`zenzero` command with exit status 2 and the key's full path. Any value can be overridden on the
command line in YAML syntax: `--set learner.batch_size=64`. The launcher writes the resolved config of a
run to `RUN_DIR/config.yaml`.
"""


def section_text(cls: type) -> str:
    """Returns the docstring of a config dataclass as one paragraph ("" if it has none of its own)."""
    doc = inspect.getdoc(cls) or ""
    if doc.startswith(f"{cls.__name__}("):  # the signature dataclasses writes when there is no docstring
        return ""
    return " ".join(doc.split())


def field_groups(cls: type) -> dict[str, str]:
    """Returns {field name: text of the comment lines above the field's group} from the class's source."""
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    groups: dict[str, str] = {}
    current, comments = "", []
    for line in lines[1:]:
        if re.match(r"    #", line):
            comments.append(line.strip().lstrip("#").strip())
            continue
        match = re.match(r"    (\w+)\s*:", line)
        if match:
            if comments:
                current = " ".join(comments)
            groups[match.group(1)] = current
        comments = []
    return groups


def show(value) -> str:
    """Returns a default value as YAML would read it, in backticks."""
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    return f"`{json.dumps(value)}`"


def allowed(meta: typing.Mapping) -> str:
    """Returns the allowed values of an option: its choices or its range ("" if any value of its type)."""
    if meta.get("choices"):
        return ", ".join(show(c) for c in meta["choices"])
    lo, hi = meta.get("min"), meta.get("max")
    if lo is not None and hi is not None:
        return f"{_num(lo)} to {_num(hi)}" if not meta.get("min_exclusive") else f"> {_num(lo)}, <= {_num(hi)}"
    if lo is not None:
        return f"> {_num(lo)}" if meta.get("min_exclusive") else f">= {_num(lo)}"
    if hi is not None:
        return f"<= {_num(hi)}"
    return ""


def _num(x: float) -> str:
    return f"{x:g}"


def _type_name(hint) -> str:
    """Returns a type as the table writes it: `float`, or `float or null` for an optional one."""
    args = typing.get_args(hint)
    if type(None) in args:
        return " or ".join("null" if a is type(None) else _type_name(a) for a in args)
    return hint.__name__ if isinstance(hint, type) else str(hint).replace("typing.", "")


def _cell(text: str, code: bool = False) -> str:
    """Returns text fit for a table cell: pipes escaped, and "<" outside code (so <name> is not read as HTML)."""
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if code else text.replace("<", "\\<")


def section(name: str, cls: type) -> list[str]:
    """Returns the markdown lines of one config section: heading, text and a table per group of fields."""
    out = [f"## `{name}`", ""]
    if text := section_text(cls):
        out += [text, ""]
    hints = typing.get_type_hints(cls)
    groups = field_groups(cls)
    header = ["| key | type | default | allowed | what it does |", "| --- | --- | --- | --- | --- |"]
    group = None
    for f in dataclasses.fields(cls):
        this_group = groups.get(f.name, "")
        if this_group != group:
            if group is not None:
                out.append("")
            if this_group:
                out += [f"*{_cell(this_group)}*", ""]
            out += header
            group = this_group
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out.append(f"| `{name}.{f.name}` | {_type_name(hints[f.name])} | {_cell(show(default), code=True)} | "
                   f"{_cell(allowed(f.metadata))} | {_cell(f.metadata.get('doc', ''))} |")
    return [*out, ""]


def generate() -> str:
    """Returns the whole text of docs/config.md."""
    hints = typing.get_type_hints(Config)
    sections = [(f.name, hints[f.name]) for f in dataclasses.fields(Config)]
    lines = [INTRO, "Sections: " + " · ".join(f"[`{name}`](#{name})" for name, _ in sections), ""]
    for name, cls in sections:
        lines += section(name, cls)
    return "\n".join(lines).rstrip("\n") + "\n"


def main() -> int:
    """Prints the config reference; returns 0."""
    sys.stdout.write(generate())
    return 0


if __name__ == "__main__":
    sys.exit(main())
