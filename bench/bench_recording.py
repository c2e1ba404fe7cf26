"""Cost of the run figure and of the recordings localmotion draws (matplotlib, Agg).

    python bench/bench_recording.py            # lesson (kinematic) and the SUMO grid, 20 s each

Prints, per case: the episode without recording, the same episode recording a GIF, the drawn
frames, the drawing cost per frame and the time to write `plot.png`. The SUMO case runs in a
fresh interpreter each time (libsumo: one simulation per process).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASE_SCRIPT = """
    import json, sys, time
    from pathlib import Path
    from localmotion.interfaces.scene import HasScenery
    from localmotion.plugins import make_backend
    from localmotion.run import prepare_run
    from localmotion.run.plot import plot_episode

    scenario, limit, record = sys.argv[1], sys.argv[2], sys.argv[3]
    run = prepare_run(
        scenario,
        overrides=[f"scenario.time_limit_s={limit}"],
        record=Path(record) if record != "-" else None,
    )
    backend = make_backend(run.config.scenario.type)
    start = time.perf_counter()
    result = run.execute(backend)
    episode_s = time.perf_counter() - start
    scenery = backend.scenery() if isinstance(backend, HasScenery) else None
    start = time.perf_counter()
    plot_episode(result, Path(record + ".png" if record != "-" else "plot.png"), run.title, scenery)
    print(json.dumps({
        "episode_s": episode_s, "plot_s": time.perf_counter() - start,
        "ticks": result.metrics["ticks"],
    }))
"""


def measure(scenario: str, limit_s: float, record: str, cwd: Path) -> dict[str, float]:
    """One run in a fresh interpreter; its timings."""
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(CASE_SCRIPT), scenario, str(limit_s), record],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def frames_of(gif: Path) -> int:
    """Frames in a GIF."""
    from PIL import Image

    with Image.open(gif) as image:
        return image.n_frames


def main() -> None:
    """Measure each case and print a Markdown table row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit-s", type=float, default=20.0, help="simulated time per run [s]")
    args = parser.parse_args()
    cases = [("lesson", "lesson"), ("SUMO grid", str(ROOT / "sumo_scenarios/grid/grid.yaml"))]
    print("| case | ticks | episode [s] | with GIF [s] | frames | per frame [ms] | plot.png [s] |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, scenario in cases:
            plain = measure(scenario, args.limit_s, "-", Path(tmp))
            gif = Path(tmp) / f"{label.replace(' ', '_')}.gif"
            drawn = measure(scenario, args.limit_s, str(gif), Path(tmp))
            frames = frames_of(gif)
            per_frame_ms = 1000.0 * (drawn["episode_s"] - plain["episode_s"]) / frames
            print(
                f"| {label} | {plain['ticks']} | {plain['episode_s']:.2f} | "
                f"{drawn['episode_s']:.2f} | {frames} | {per_frame_ms:.0f} | "
                f"{plain['plot_s']:.2f} |"
            )


if __name__ == "__main__":
    main()
