"""Every scenario a user can run by name or by a file that ships with localmotion.

- the scenarios the registered backends name (`localmotion run lesson`);
- the scenario and run files of the source tree: the bundled SUMO roads in `sumo_scenarios/`
  and the files in `examples/` (benchmark files, which list `controllers`, are not scenarios).

Each comes with one line saying what it is: a file's leading comment (its first sentence), else
the scenario's own `describe()`.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path as FilePath

import localmotion
from localmotion.config.loading import read_config_file, run_mapping
from localmotion.errors import LocalmotionError
from localmotion.plugins import backends
from localmotion.plugins.registry import named_scenarios

SCENARIO_FOLDERS = ("sumo_scenarios", "examples")  # where the source tree keeps scenario files
FILE_SUFFIXES = (".yaml", ".yml", ".toml")


@dataclass(frozen=True)
class ScenarioItem:
    """One runnable scenario: what to pass to `localmotion run`, its backend, what it is."""

    ref: str
    backend: str
    description: str


def source_root() -> FilePath | None:
    """The top folder of the source tree localmotion runs from, if it has scenario folders."""
    root = FilePath(localmotion.__file__).resolve().parents[1]
    return root if any((root / name).is_dir() for name in SCENARIO_FOLDERS) else None


def named_items() -> list[ScenarioItem]:
    """The scenarios registered backends name, described by their validated models."""
    items = []
    for name, data in named_scenarios().items():
        kind = str(data.get("type", ""))
        model = backends().get(kind).config.model_validate(dict(data))
        items.append(ScenarioItem(name, kind, model.describe()))
    return items


def bundled_files(root: FilePath | None = None) -> list[FilePath]:
    """The scenario and run files under the source tree's scenario folders, sorted."""
    root = root or source_root()
    if root is None:
        return []
    found = []
    for folder in SCENARIO_FOLDERS:
        for file in sorted((root / folder).rglob("*")):
            data = _read(file) if file.suffix.lower() in FILE_SUFFIXES else {}
            if ("scenario" in data or "type" in data) and "controllers" not in data:
                found.append(file)  # a run file or a bare scenario, not a benchmark file
    return found


def file_items(cwd: FilePath, root: FilePath | None = None) -> list[ScenarioItem]:
    """The bundled files, named as `localmotion run` takes them from `cwd`."""
    items = []
    for file in bundled_files(root):
        data = run_mapping(_read(file))
        kind = str(data["scenario"].get("type", "?"))
        items.append(ScenarioItem(_relative(file, cwd), kind, _file_description(file, data)))
    return items


def _read(file: FilePath) -> dict:
    try:
        return read_config_file(file)
    except LocalmotionError:
        return {}


def _relative(file: FilePath, cwd: FilePath) -> str:
    """`file` relative to `cwd` when it lies below it, else absolute."""
    try:
        return file.relative_to(cwd.resolve()).as_posix()
    except ValueError:
        return os.fspath(file)


def _file_description(file: FilePath, data: dict) -> str:
    """The first sentence of the file's leading comment, else its scenario's `describe()`."""
    lines = []
    for line in file.read_text(errors="replace").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    comment = " ".join(lines)
    if comment:
        return re.split(r"(?<=[.!?])\s", comment, maxsplit=1)[0]
    try:
        kind = data["scenario"].get("type", "")
        context = {"base_dir": file.parent}
        model = backends().get(kind).config.model_validate(data["scenario"], context=context)
    except (LocalmotionError, ValueError):
        return ""
    return model.describe()
