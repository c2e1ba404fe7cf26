"""The layer contract of docs/architecture.md holds, and no code outside the plugins names a built-in."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
import tokenize
from pathlib import Path

from localmotion.plugins import backends, controllers

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "localmotion"


def test_imports_follow_the_layers_without_circles() -> None:
    exe = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(exe)], cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def _string_literals(file: Path) -> list[tuple[int, str]]:
    """(line, value) of every plain string literal in `file` (f-string parts excluded)."""
    found = []
    for token in tokenize.generate_tokens(io.StringIO(file.read_text()).readline):
        if token.type == tokenize.STRING:
            try:
                value = ast.literal_eval(token.string)
            except (ValueError, SyntaxError):
                continue
            if isinstance(value, str):
                found.append((token.start[0], value))
    return found


def test_no_builtin_plugin_is_named_outside_the_plugins() -> None:
    # What the rest of the code needs to know of a plugin is read through the registry, so a
    # string such as "sumo" or "pure_pursuit" has no business outside the plugin's own package.
    builtin = {e.name for e in controllers().builtin()} | {e.name for e in backends().builtin()}
    assert {"pure_pursuit", "stanley", "kinematic", "sumo", "highway"} <= builtin
    named = []
    for file in sorted(PACKAGE.rglob("*.py")):
        own = file.relative_to(PACKAGE).parts
        for line, value in _string_literals(file):
            if value in builtin and own[:2] != ("backends", value):
                named.append(f"{file.relative_to(ROOT)}:{line}: {value!r}")
    assert not named, "built-in plugin names outside their plugin:\n" + "\n".join(named)
