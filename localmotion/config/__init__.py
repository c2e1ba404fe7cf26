"""Config layer: run files validated against the registered plugins' models."""

from localmotion.config.files import read_config_file
from localmotion.config.loading import (
    ConfigError,
    RunConfig,
    apply_overrides,
    load_run,
)

__all__ = ["ConfigError", "RunConfig", "apply_overrides", "load_run", "read_config_file"]
