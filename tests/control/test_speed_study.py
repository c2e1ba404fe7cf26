"""The speed study of the README (`examples/speed-study.yaml`), cut short, writes its plots."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "examples" / "speed-study.yaml"

pytestmark = pytest.mark.xdist_group("default-benchmark-and-speed-study")  # pyproject.toml


def test_the_speed_study_runs_and_plots_each_metric_against_each_swept_field(
    tmp_path: Path,
) -> None:
    """The study as written, on one seed, two of its speeds and a 40 m road: the same
    controllers, car, delays and noise, and the three figures docs/vehicles.md names."""
    study = yaml.safe_load(STUDY.read_text())
    study.update(seeds=[0], speeds_mps=study["speeds_mps"][:2])
    for scenario in study["scenarios"]:
        scenario["path"] = {**scenario["path"], "length_m": 40.0}
    file = tmp_path / "speed-study.yaml"
    file.write_text(yaml.safe_dump(study))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "localmotion", "bench", str(file), "-o", str(out)]
    done = subprocess.run([*command, "--executor", "inline"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    pngs = sorted(p.name for p in (out / "plots").glob("swept-*.png"))
    assert pngs == [
        "swept-speed.png",
        "swept-vehicle-actuators-steer_delay_s.png",
        "swept-vehicle-sensing-position_std_m.png",
    ]
    assert all(f"plots/{name}" in (out / "report.md").read_text() for name in pngs)
