"""Scenarios named by a string: a scenario or run file, or a scenario a backend names."""

from __future__ import annotations

import copy
from pathlib import Path as FilePath
from typing import Any

from localmotion.config.loading import read_config_file, run_mapping
from localmotion.errors import ConfigError
from localmotion.hints import did_you_mean
from localmotion.plugins.registry import named_scenarios

SCENARIO_SUFFIXES = (".yaml", ".yml", ".toml")
BUNDLED_ROOT = FilePath(__file__).resolve().parents[2]  # the source tree's root
BUNDLED_SUMO = BUNDLED_ROOT / "sumo_scenarios"  # in a source checkout; a wheel has none


def bundled_sumo_scenarios() -> list[FilePath]:
    """The scenario files shipped in `sumo_scenarios/` (one folder per network), sorted; none
    where localmotion is installed without its source tree."""
    return sorted(BUNDLED_SUMO.glob("*/*.yaml"))


def scenario_ref(ref: str, base_dir: FilePath) -> tuple[str, dict[str, Any], FilePath | None]:
    """(short name, run mapping, folder its relative paths start from) for `ref`.

    A file is looked for relative to `base_dir`; otherwise `ref` must be a scenario name that a
    registered backend declares (its `named_scenarios`).
    """
    file = base_dir / ref
    if file.suffix.lower() in SCENARIO_SUFFIXES or file.exists():
        return file.stem, run_mapping(read_config_file(file)), file.parent.resolve()
    named = named_scenarios()
    if ref not in named:
        raise ConfigError(
            f"'{ref}' is neither a scenario file nor a built-in scenario."
            f"{did_you_mean(ref, list(named))} "
            f"Built-in: {', '.join(named)}; files end in {', '.join(SCENARIO_SUFFIXES)}"
        )
    return ref, {"scenario": copy.deepcopy(dict(named[ref]))}, None
