"""The layer contract of docs/architecture.md holds, and no code outside the plugins names a built-in."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
import tokenize
import typing
from pathlib import Path

from localmotion.control import BicycleConfig, PursuitConfig, UnicycleConfig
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


def _names_and_strings(file: Path) -> tuple[set[str], set[str]]:
    """(Every name `file` binds, reads, imports or reads as an attribute; its strings.)"""
    names: set[str] = set()
    strings: set[str] = set()
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.Name):
            names.add(node.id)
        elif isinstance(node, ast.Attribute):
            names.add(node.attr)
        elif isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names.update(part for alias in node.names for part in alias.name.split("."))
            names.update((getattr(node, "module", None) or "").split("."))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            strings.add(node.value)
    return names, strings


def _fields(models: list[type]) -> set[str]:
    """The field names of pydantic `models` and of the models nested in their fields."""
    found: set[str] = set()
    todo, seen = list(models), set()
    while todo:
        model = todo.pop()
        if model in seen or not hasattr(model, "model_fields"):
            continue
        seen.add(model)
        for name, info in model.model_fields.items():
            found.add(name)
            todo.extend(typing.get_args(info.annotation) or [info.annotation])
    return found


def _builtin_vocabulary() -> tuple[set[str], set[str]]:
    """(The names that name a built-in controller: its name, its class's and its module's,
    and the words of its name its base classes lack, upper-cased as a law code would be;
    the config fields only a built-in controller's own `Config` declares.)"""
    entries = list(controllers().builtin())
    names = {"localmotion_plugins", "PURSUIT"}  # the law code the loop once gave pure_pursuit
    core = _fields([PursuitConfig, UnicycleConfig, BicycleConfig, *(e.config for e in backends())])
    own_fields: set[str] = set()
    for entry in entries:
        names |= {entry.name, entry.cls.__name__, entry.cls.__module__.rsplit(".", 1)[-1]}
        words = set(entry.name.split("_")) - {"pure", "pursuit"}  # `control`'s own words
        names |= {word.upper() for word in words} | {entry.name.upper()}
        own_fields |= _fields([entry.config]) - core
    return names, own_fields


def test_the_core_holds_no_built_in_law() -> None:
    """Nothing outside the plugins names a built-in controller's module or class or spells its
    law code (as a branch on it would), nor spells a config field only a built-in's `Config`
    has (as a table of its parameters would): a law reaches the core through its
    declaration, read from the registry."""
    names, own_fields = _builtin_vocabulary()
    assert {"stanley", "Stanley", "STANLEY", "ADAPTIVE", "CIRCLE", "REGULATED"} <= names
    assert {"softening_mps", "curvature_gain_m", "rotate_speed_mps", "gain"} <= own_fields
    found = []
    for file in sorted(PACKAGE.rglob("*.py")):
        in_names, in_strings = _names_and_strings(file)
        hits = (in_names & names) | (in_strings & (names | own_fields))
        found += [f"{file.relative_to(ROOT)}: {name!r}" for name in sorted(hits)]
    assert not found, "built-in controllers named in the core:\n" + "\n".join(found)


def test_the_scalar_loop_never_imports_numba() -> None:
    # A SUMO episode runs the scalar loop in a fresh interpreter: numba's import (~0.6 s)
    # is not its to pay. Here a fresh interpreter runs the lesson's episode on that loop, then
    # 3 s of the bundled ring road on SUMO (libsumo).
    ring = ROOT / "sumo_scenarios" / "ring"
    script = (
        "import sys\n"
        "from localmotion.backends.kinematic.builtin import LESSON_SCENARIO\n"
        "from localmotion.config.loading import load_run\n"
        "from localmotion.run.batch import run_task\n"
        "from localmotion.run.tasks import EpisodeTask\n"
        "config = load_run({'scenario': LESSON_SCENARIO})\n"
        "result = run_task(EpisodeTask(config.scenario, config.controller, 0))\n"
        f"sumo = {{'type': 'sumo', 'net_file': {str(ring / 'ring.net.xml')!r},\n"
        f"        'routes_files': [{str(ring / 'ring.rou.xml')!r}],\n"
        "        'route_edges': ['e0', 'e1'], 'time_limit_s': 3.0}\n"
        "road = load_run({'scenario': sumo})\n"
        "ticks = len(run_task(EpisodeTask(road.scenario, road.controller, 0)).log.rows)\n"
        "print(result.status.value, ticks > 10, 'numba' in sys.modules)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["goal", "True", "False"]
