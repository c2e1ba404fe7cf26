"""The bundled Luxembourg network for tests: built by `sumo_scenarios/build.py` if missing,
once across test processes (a file lock)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import textwrap
from pathlib import Path

from filelock import FileLock

ROOT = Path(__file__).resolve().parents[2]
FOLDER = ROOT / "sumo_scenarios" / "luxembourg"


def luxembourg_folder() -> Path:
    """The scenario folder, its network and traffic built."""
    spec = importlib.util.spec_from_file_location("build", ROOT / "sumo_scenarios" / "build.py")
    assert spec is not None and spec.loader is not None
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    with FileLock(str(FOLDER / ".build.lock")):
        return build.luxembourg_built()


def city_episodes(script: str, routes: list[list[str]]) -> list[dict]:
    """The JSON lines `script` prints given the scenario folder and `routes`, run in a fresh
    interpreter (libsumo runs one simulation per process)."""
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            textwrap.dedent(script),
            str(luxembourg_folder()),
            json.dumps(routes),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
