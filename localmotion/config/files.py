"""Reading the user's input files with limits: size, encoding, YAML alias expansion, nesting.

Every failure is an `InputFileError` naming the file and saying what is wrong, raised before
anything large is built in memory: a file over its size limit is not read, a YAML file whose
aliases expand to too many values is refused before it is turned into Python objects.
"""

from __future__ import annotations

import tomllib
from pathlib import Path as FilePath
from typing import Any

import yaml

from localmotion.errors import InputFileError

MAX_CONFIG_BYTES = 1 << 20  # largest run or benchmark file read [bytes] (1 MiB)
MAX_CONFIG_VALUES = 200_000  # values a config file may hold, counting every alias use
MAX_CONFIG_DEPTH = 50  # nesting depth of mappings and lists a config file may have
CONFIG_SUFFIXES = (".yaml", ".yml", ".toml")

_Loader: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_text(file: FilePath, max_bytes: int) -> str:
    """The UTF-8 text of `file` (a leading BOM dropped), or an `InputFileError`."""
    if not file.exists():
        raise InputFileError(file, "no such file")
    if not file.is_file():
        raise InputFileError(file, "not a regular file")
    size = file.stat().st_size
    if size > max_bytes:
        raise InputFileError(
            file, f"{size:,} bytes is larger than the limit of {max_bytes:,} bytes"
        )
    try:
        with file.open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise InputFileError(file, f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:  # grew while being read
        raise InputFileError(file, f"larger than the limit of {max_bytes:,} bytes")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        bad = data[exc.start : exc.start + 1]
        raise InputFileError(
            file, f"not UTF-8 text (byte {bad!r} at line {line}); save it as UTF-8"
        ) from None


def read_config_file(file: FilePath) -> dict[str, Any]:
    """A YAML (.yaml/.yml) or TOML (.toml) file as a mapping, within the limits above."""
    suffix = file.suffix.lower()
    if suffix not in CONFIG_SUFFIXES:
        raise InputFileError(
            file, f"unknown config format '{file.suffix}'; use {', '.join(CONFIG_SUFFIXES)}"
        )
    text = read_text(file, MAX_CONFIG_BYTES)
    kind = "TOML" if suffix == ".toml" else "YAML"
    try:
        # _BoundedLoader is a SafeLoader subclass
        data = tomllib.loads(text) if kind == "TOML" else yaml.load(text, Loader=_BoundedLoader)
    except (yaml.YAMLError, tomllib.TOMLDecodeError) as exc:
        first_line = str(exc).strip().splitlines()[0]
        raise InputFileError(file, f"not valid {kind}: {first_line}") from None
    except _RefusedYamlError as exc:
        raise InputFileError(file, str(exc)) from None
    except RecursionError:
        raise InputFileError(
            file, f"nested more than {MAX_CONFIG_DEPTH} levels deep; at most that is allowed"
        ) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputFileError(
            file, f"expected a mapping of keys at the top, got {type(data).__name__}"
        )
    return data


class _RefusedYamlError(Exception):
    """A YAML document that expands beyond the limits, or repeats a key."""


class _BoundedLoader(_Loader):  # type: ignore[misc, valid-type]
    """PyYAML's safe loader that measures a document before building it."""

    def construct_document(self, node: yaml.Node) -> Any:
        _check_expansion(node)
        return super().construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> Any:
        _check_unique_keys(node)
        return super().construct_mapping(node, deep=deep)


def _check_unique_keys(node: yaml.MappingNode) -> None:
    """Refuse a mapping that gives one key twice (YAML would keep the last silently)."""
    seen: set[Any] = set()
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode) or key.tag == "tag:yaml.org,2002:merge":
            continue
        if key.value in seen:
            raise _RefusedYamlError(
                f"line {key.start_mark.line + 1}: key '{key.value}' is given twice in one "
                "mapping (YAML would keep the last silently); keep one"
            )
        seen.add(key.value)


def _check_expansion(root: yaml.Node) -> None:
    """Refuse a node graph that expands to more than MAX_CONFIG_VALUES values, nests deeper
    than MAX_CONFIG_DEPTH or refers to itself (aliases are counted at every use)."""
    sizes: dict[int, int] = {}  # expanded size of each finished node, by id
    open_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        children = _children(node)
        if done:
            open_nodes.discard(key)
            sizes[key] = 1 + sum(sizes[id(child)] for child in children)
            if sizes[key] > MAX_CONFIG_VALUES:
                raise _RefusedYamlError(
                    f"expands to more than {MAX_CONFIG_VALUES:,} values (YAML aliases repeat "
                    "what they refer to); write the values out or use fewer aliases"
                )
            continue
        if key in sizes:
            continue
        if key in open_nodes:
            raise _RefusedYamlError("a YAML alias refers to a value that contains it")
        if len(open_nodes) >= MAX_CONFIG_DEPTH:
            raise RecursionError
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in children if id(child) not in sizes)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []
