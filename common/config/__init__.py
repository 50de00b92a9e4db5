"""The typed, documented, frozen configuration of a run, loaded from YAML (see `schema` and `loader`)."""

from zenzero.config.loader import ConfigError, apply_override, load_config
from zenzero.config.schema import (
    AlgorithmConfig,
    ArrangerConfig,
    BusConfig,
    CollectorConfig,
    Config,
    EnvConfig,
    EvaluatorConfig,
    LearnerConfig,
    RunConfig,
    option,
)

__all__ = ["AlgorithmConfig", "ArrangerConfig", "BusConfig", "CollectorConfig", "Config", "ConfigError", "EnvConfig",
           "EvaluatorConfig", "LearnerConfig", "RunConfig", "apply_override", "load_config", "option"]
