"""`localmotion controllers`, `backends` and `scenarios` fit 80 columns without cutting a name
or a default, and use a wider terminal to wrap less."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from localmotion.cli.listing import show_entries, show_scenarios
from localmotion.config.describe import default_text
from localmotion.plugins import backends, controllers
from localmotion.run.catalogue import bundled_files, file_items, named_items

ROOT = Path(__file__).resolve().parents[2]


def render(width: int, draw) -> list[str]:
    """The lines `draw(console)` prints on a terminal `width` columns wide."""
    console = Console(file=io.StringIO(), width=width, color_system=None, force_terminal=False)
    draw(console)
    return console.file.getvalue().splitlines()


def controllers_at(width: int) -> list[str]:
    return render(width, lambda c: show_entries(c, list(controllers()), "controller"))


@pytest.mark.parametrize("registry", [controllers, backends], ids=["controllers", "backends"])
def test_every_name_and_default_is_whole_at_80_columns(registry) -> None:
    lines = render(80, lambda c: show_entries(c, list(registry()), "entry"))
    assert max(len(line) for line in lines) <= 80
    flowing = " ".join(" ".join(lines).split())  # wrapped descriptions read on, uncut
    stripped = [line.strip() for line in lines]
    for entry in registry():
        assert any(line.startswith(entry.name) for line in stripped), entry.name
        for name, field in entry.config.model_fields.items():
            if name == "type":
                continue
            default = default_text(name, field)
            row = re.compile(rf"^{re.escape(name)} +{re.escape(default)}( |$)")
            assert any(row.match(line) for line in stripped), (
                f"{entry.name}.{name} = {default} is not on one line at 80 columns"
            )
            description = " ".join((field.description or "").split())
            assert description in flowing, f"{entry.name}.{name}: description cut"


def test_a_wider_terminal_wraps_less() -> None:
    narrow, wide = controllers_at(80), controllers_at(160)
    assert max(len(line) for line in wide) <= 160
    assert max(len(line.rstrip()) for line in wide) > 100  # the width is used
    assert len(wide) < 0.8 * len(narrow)


def test_scenarios_lists_every_name_and_bundled_file_with_a_line_on_it() -> None:
    named, files = named_items(), file_items(ROOT)
    lines = render(80, lambda c: show_scenarios(c, named, files, list(backends())))
    assert max(len(line) for line in lines) <= 80
    text = "\n".join(lines)
    for item in [*named, *files]:
        assert re.search(rf"^{re.escape(item.ref)}  ", text, flags=re.M), item.ref
        assert item.description, f"{item.ref} has no description"
    refs = {item.ref for item in files}
    assert {"sumo_scenarios/grid/grid.yaml", "examples/racetrack.yaml"} <= refs
    assert {f.relative_to(ROOT).as_posix() for f in bundled_files(ROOT)} == refs
    assert "examples/lookahead-sweep.yaml" not in refs  # a benchmark file is not a scenario
    assert {"lesson", "three_point_turn", "random"} <= {item.ref for item in named}
    backends_listed = {item.backend for item in files}
    assert {"sumo", "highway", "kinematic"} <= backends_listed


def test_the_command_prints_the_catalogue(tmp_path: Path) -> None:
    env = {**os.environ, "COLUMNS": "80"}
    done = subprocess.run(
        [sys.executable, "-m", "localmotion", "scenarios"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "sumo_scenarios/ring/ring.yaml" in done.stdout
    assert re.search(r"^lesson +kinematic +y = A·sin", done.stdout, flags=re.M)
    elsewhere = subprocess.run(
        [sys.executable, "-m", "localmotion", "scenarios"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        str(ROOT / "sumo_scenarios" / "ring" / "ring.yaml") in elsewhere.stdout.replace("\n", "")
        or "ring.yaml" in elsewhere.stdout
    )
