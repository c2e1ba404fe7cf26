"""The public names of `localmotion.sweep` resolve (they are imported on first use)."""

from __future__ import annotations

import subprocess
import sys

import localmotion.sweep as bench


def test_every_public_name_resolves() -> None:
    for name in bench.__all__:
        assert getattr(bench, name) is not None, name


def test_running_episodes_does_not_import_plotting() -> None:
    code = (
        "import sys\n"
        "from localmotion.sweep import default_plan, run_spec\n"
        "record = run_spec(default_plan().episodes[0])\n"
        "assert record['status'] == 'goal', record\n"
        "print('matplotlib' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
