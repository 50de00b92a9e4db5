"""Loading a config from YAML: `load_config` rejects unknown keys, wrong types and out-of-range values
with a `ConfigError` naming the key's full path, and checks the settings that depend on each other."""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any

import yaml

from zenzero.config.schema import AlgorithmConfig, Config


class ConfigError(ValueError):
    """A config file or override is invalid; the message names the key's full path."""


def load_config(path: str | Path | None, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Returns the Config of a YAML file (None: the defaults) with `key.path=value` overrides applied. A file
    may name another in `base:` (relative to its own folder): its settings are laid over the base's, section
    by section, so that a config says only how it differs from the one it builds on."""
    data: Any = {} if path is None else _read(Path(path), ())
    for item in overrides:
        apply_override(data, item)
    config = _build(Config, data, "")
    _check_consistency(config)
    return config


def _read(path: Path, chain: tuple[Path, ...]) -> dict:
    """Returns the mapping of a config file with its `base:` chain merged in."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path} is not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{path}: base: expected the file name of the config this one builds on, got "
                          f"{_describe(base)}")
    chain = (*chain, path.resolve())
    base_path = path.parent / base
    if base_path.resolve() in chain:
        raise ConfigError(f"{path}: base: {base} leads back to {base_path} (a cycle of bases)")
    return _merged(_read(base_path, chain), data)


def _merged(base: dict, over: dict) -> dict:
    """Returns `base` with `over` laid on it: mappings merged key by key, anything else replaced."""
    out = dict(base)
    for key, value in over.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def apply_override(data: dict, item: str) -> None:
    """Sets `a.b.c=value` (value parsed as YAML) in the nested dict `data`."""
    key, sep, raw = item.partition("=")
    if not sep or not key:
        raise ConfigError(f"override {item!r}: expected KEY.PATH=VALUE")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"override {item!r}: {part} is not a section")
    node[parts[-1]] = value


def _build(cls: type, data: Any, path: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{path or 'config'}: expected a mapping, got {_describe(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            known = ", ".join(fields)
            raise ConfigError(f"{_join(path, str(key))}: unknown key (known keys here: {known})")
    values = {}
    for name, f in fields.items():
        if name not in data:
            continue
        key_path = _join(path, name)
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            values[name] = _build(hint, data[name], key_path)
        else:
            values[name] = _convert(data[name], hint, key_path)
            _check_range(values[name], f.metadata, key_path)
    return cls(**values)


def _convert(value: Any, hint: Any, path: str):
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in typing.get_args(hint):
            return None
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
        origin = typing.get_origin(hint)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {_describe(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {_describe(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: expected a number, got {_describe(value)}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            quote = f" (quote it: '{value}')" if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
            raise ConfigError(f"{path}: expected a string, got {_describe(value)}{quote}")
        return value
    if hint is dict or origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping, got {_describe(value)}")
        return dict(value)
    if hint is list or origin is list:
        if not isinstance(value, list):
            raise ConfigError(f"{path}: expected a list, got {_describe(value)}")
        return value
    raise ConfigError(f"{path}: unsupported type {hint}")  # a bug in the dataclass, not in the file


def _check_range(value: Any, meta: Any, path: str) -> None:
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise ConfigError(f"{path}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    lo, hi = meta.get("min"), meta.get("max")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value != value:
            raise ConfigError(f"{path}: expected a number, got NaN")
        if lo is not None and (value < lo or (meta.get("min_exclusive") and value == lo)):
            rel = ">" if meta.get("min_exclusive") else ">="
            raise ConfigError(f"{path}: expected a value {rel} {lo}, got {value}")
        if hi is not None and value > hi:
            raise ConfigError(f"{path}: expected a value <= {hi}, got {value}")


def _check_consistency(config: Config) -> None:
    schedule = config.algorithm.temperature_schedule
    path = "algorithm.temperature_schedule"
    if not schedule:
        raise ConfigError(f"{path}: expected at least one [step, temperature] pair")
    last_step = -1
    for i, pair in enumerate(schedule):
        if (not isinstance(pair, list) or len(pair) != 2 or isinstance(pair[0], bool)
                or not isinstance(pair[0], int) or not isinstance(pair[1], (int, float))
                or isinstance(pair[1], bool)):
            raise ConfigError(f"{path}[{i}]: expected [step, temperature], got {pair!r}")
        if pair[0] <= last_step:
            raise ConfigError(f"{path}[{i}]: steps must increase, got {pair[0]} after {last_step}")
        if not pair[1] > 0:
            raise ConfigError(f"{path}[{i}]: temperature must be > 0, got {pair[1]}")
        last_step = pair[0]
    if schedule[0][0] != 0:
        raise ConfigError(f"{path}[0]: the first pair must start at step 0, got {schedule[0][0]}")
    algo = config.algorithm
    default_schedule = AlgorithmConfig.__dataclass_fields__["temperature_schedule"].default_factory()
    if algo.temperature_decay_steps and schedule != default_schedule:
        raise ConfigError("algorithm.temperature_decay_steps: gives the temperature schedule itself; set it or "
                          "algorithm.temperature_schedule, not both")
    unknown = [kind for kind in algo.augmentation if kind not in ("shift", "intensity")]
    if unknown:
        raise ConfigError(f"algorithm.augmentation: expected a list of shift and intensity, got {unknown[0]!r}")
    if algo.consistency_loss_weight > 0 and algo.unroll_steps == 0:
        raise ConfigError("algorithm.consistency_loss_weight: the consistency loss compares the latents the dynamics "
                          "reach in the unroll with the next observations', and algorithm.unroll_steps is 0 (set "
                          "unroll_steps to 1 or more, or the weight to 0)")
    acfg = config.arranger
    if acfg.reanalyze_ratio > 0 and acfg.reanalyze_wait and acfg.reanalyze_workers == 0:
        raise ConfigError("arranger.reanalyze_workers: 0 with arranger.reanalyze_ratio above 0 and reanalyze_wait: the "
                          "learner would wait for reanalyzed batches that no launched worker makes (start at least "
                          "one, or set reanalyze_wait false to serve plain batches while none joins)")
    if config.arranger.min_size > config.arranger.capacity:
        raise ConfigError(f"arranger.min_size: {config.arranger.min_size} is above arranger.capacity "
                          f"{config.arranger.capacity}; sampling would never start")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"
