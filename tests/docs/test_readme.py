"""The README and the quick start work as pasted, in a scratch folder like a fresh clone's.

Every `localmotion` command of the README's first block and tour and of the quick start's
command blocks runs, in order, in one scratch folder that holds `examples/` and
`sumo_scenarios/` as a clone does; a command that exits non-zero fails the test with its output.
To keep the run short, commands on the SUMO and highway-env scenarios and commands that record
get a 5 s time limit (`--set scenario.time_limit_s=5`, which they accept); the full racetrack lap
and the example benchmark are checked to finish on their own. The install commands are checked
against `.ci/run`, which runs them.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.xdist_group("default-benchmark-and-speed-study")  # pyproject.toml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SHORT_LIMIT = "scenario.time_limit_s=5"
SIMULATOR_FILES = ("sumo_scenarios/", "examples/racetrack")


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.M | re.S)


def _commands(block: str) -> list[str]:
    """The `localmotion` commands of a shell block, comments dropped, `a && b` split."""
    found = []
    for line in block.splitlines():
        for part in line.split("#", 1)[0].split("&&"):
            if part.strip().startswith("localmotion"):
                found.append(part.strip())
    return found


def readme_commands() -> list[str]:
    """The README's first block (its `localmotion` part) and its tour, in order."""
    readme = (ROOT / "README.md").read_text()
    first, *_ = _blocks(readme, "bash")
    tour = readme[readme.index("## A tour") :]
    return _commands(first) + _commands(_blocks(tour, "bash")[0])


def quickstart_commands() -> list[str]:
    """Every `localmotion` command of the quick start's shell blocks, in order."""
    blocks = _blocks((DOCS / "quickstart.md").read_text(), "bash")
    return [c for block in blocks for c in _commands(block)]


def _argv(command: str) -> list[str]:
    args = shlex.split(command)[1:]
    slow = args[:1] == ["run"] and (
        "--record" in args or any(f in command for f in SIMULATOR_FILES)
    )
    return [*_localmotion(), *args, *(["--set", SHORT_LIMIT] if slow else [])]


def _localmotion() -> list[str]:
    script = Path(sys.executable).with_name("localmotion")
    found = str(script) if script.is_file() else shutil.which("localmotion")
    return [found] if found else [sys.executable, "-m", "localmotion"]


def _needs_extras() -> None:
    for module in ("libsumo", "sumolib", "highway_env"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is missing: the tour needs the sumo and highway extras")


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the clone's example files, where the commands run and write."""
    folder = tmp_path_factory.mktemp("tour")
    for name in ("examples", "sumo_scenarios"):
        shutil.copytree(ROOT / name, folder / name, ignore=shutil.ignore_patterns("*.egg-info"))
    return folder


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "LOCALMOTION_BLOCK_PLUGINS"}
    env["COLUMNS"] = "100"
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_tour_is_found() -> None:
    commands = readme_commands()
    assert commands[0] == "localmotion bench"
    assert any(c.startswith("localmotion compare") for c in commands)
    assert len(quickstart_commands()) >= 8


def test_readme_commands_run_as_pasted(scratch: Path) -> None:
    _needs_extras()
    for command in readme_commands():
        done = _run(_argv(command), scratch)
        assert done.returncode == 0, f"`{command}` failed:\n{done.stdout}\n{done.stderr}"
    out = scratch / "out"
    assert (out / "three_point_turn.gif").stat().st_size > 10_000
    assert (out / "lap.gif").stat().st_size > 10_000
    records = (scratch / "localmotion-out" / "bench-lookahead-sweep" / "results.jsonl").read_text()
    statuses = [json.loads(line)["status"] for line in records.splitlines()]
    assert statuses and set(statuses) == {"goal"}, "an episode of the example benchmark failed"


def test_quickstart_commands_run_as_pasted(scratch: Path) -> None:
    for command in quickstart_commands():
        if command == "localmotion bench":
            continue  # the README's first command, run above
        done = _run(_argv(command), scratch)
        assert done.returncode == 0, f"`{command}` failed:\n{done.stdout}\n{done.stderr}"
    seeds = [
        json.loads((scratch / "out" / name / "metrics.json").read_text())
        for name in ("s_curve", "s_curve-4")
    ]
    assert seeds[0]["seed"] == 3 and seeds[1]["seed"] == 4  # the file's seed, then --seed
    assert seeds[0]["metrics"]["rms_cross_track_m"] != seeds[1]["metrics"]["rms_cross_track_m"]


def test_python_snippet_is_the_cli_run(tmp_path: Path) -> None:
    """The README's Python block prints what `localmotion run` (the lesson) measures."""
    readme = (ROOT / "README.md").read_text()
    (snippet,) = _blocks(readme, "python")[:1]
    done = subprocess.run(
        [sys.executable, "-c", snippet], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    cli = _run([*_localmotion(), "run", "-o", "lesson", "--no-plot"], tmp_path)
    assert cli.returncode == 0, cli.stderr
    metrics = json.loads((tmp_path / "lesson" / "metrics.json").read_text())["metrics"]
    expected = f"{metrics['status']} {round(metrics['rms_cross_track_m'], 4)}"
    assert done.stdout.strip() == expected
    assert f"# {expected}" in snippet  # the comment in the README says what it prints
    assert snippet in (DOCS / "quickstart.md").read_text()


def test_install_commands_are_the_ones_ci_runs() -> None:
    readme = (ROOT / "README.md").read_text()
    first = _blocks(readme, "bash")[0].splitlines()
    assert first[0].startswith("python3 -m pip install -e '.[sumo]' && ")  # the main job's extra
    install, test = (part.strip() for part in first[1].split("&&"))
    ci = (ROOT / ".ci" / "run").read_text()
    ci_install = re.search(r"pip install (?:-q )?(-e '\.\[.*)$", ci, flags=re.M)
    assert ci_install is not None
    assert install == f"python3 -m pip install {ci_install.group(1)}"
    assert re.search(rf"^{re.escape(test)}$", ci, flags=re.M), f"{test} is not in .ci/run"


def test_every_example_file_the_pages_name_exists() -> None:
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    named = {
        match
        for page in pages
        for match in re.findall(r"examples/[\w./-]+\.(?:ya?ml|toml|sh)", page.read_text())
    }
    assert {"examples/s_curve.yaml", "examples/racetrack.yaml"} <= named
    missing = sorted(name for name in named if not (ROOT / name).is_file())
    assert not missing, f"files the pages name but examples/ lacks: {missing}"


def test_shown_example_files_match_the_files() -> None:
    """A block introduced as '... `examples/NAME`:' is that file, verbatim."""
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    shown = 0
    for page in pages:
        text = page.read_text()
        pattern = r"`(examples/[\w/-]+\.\w+)`(?: \([^)]*\))?:\n\n```\w+\n(.*?)^```"
        for name, body in re.findall(pattern, text, flags=re.M | re.S):
            assert body == (ROOT / name).read_text(), f"{page.name} shows another {name}"
            shown += 1
    assert shown >= 5


def test_racetrack_example_completes_its_lap() -> None:
    if importlib.util.find_spec("highway_env") is None:
        pytest.skip("the highway extra is not installed")
    from localmotion.run import prepare_run

    run = prepare_run("examples/racetrack.yaml", base_dir=ROOT)
    result = run.execute()
    assert result.status.value == "goal", result.metrics
    assert result.metrics["time_to_goal_s"] < run.config.scenario.time_limit_s
    assert result.metrics["completion"] > 0.98


def test_every_extra_is_installed_with_the_line_errors_print() -> None:
    """Outside the two clone commands at the top, installing an extra is always spelt as
    `localmotion.errors.install_line` spells it in the 'needs the extra' messages."""
    from localmotion.errors import install_line

    readme = (ROOT / "README.md").read_text()
    top = [line for line in _blocks(readme, "bash")[0].splitlines() if line]
    pages = [ROOT / "README.md", ROOT / "sumo_scenarios" / "README.md", *DOCS.rglob("*.md")]
    checked = 0
    for page in pages:
        for line in page.read_text().splitlines():
            if line.strip() in top:
                continue
            for command in re.findall(r"(?:python3 -m )?pip install [^`\n]*?\]'?", line):
                extra = re.search(r"\[([\w,-]+)\]", command)
                assert extra is not None and "," not in extra.group(1), command
                expected = install_line(extra.group(1))
                assert command == expected, f"{page.name}: `{command}`; errors say `{expected}`"
                checked += 1
    assert checked >= 5
