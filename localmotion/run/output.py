"""Episode files a person can open: per-tick CSV, metrics JSON and the PNG figure."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path as FilePath
from typing import Any

from localmotion.errors import InputFileError
from localmotion.interfaces.scene import Scenery
from localmotion.run.episode import EpisodeResult
from localmotion.run.log import json_safe


def make_folder(folder: FilePath) -> None:
    """Create an output folder, or raise an `InputFileError` naming it (or a symbolic link
    inside it: a planted link would have a run overwrite its target)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputFileError(folder, f"cannot create the output folder ({exc.strerror})") from None
    for parent, dirs, files in os.walk(folder):  # links are listed, not followed
        for name in (*dirs, *files):
            if os.path.islink(os.path.join(parent, name)):
                raise InputFileError(
                    FilePath(parent) / name,
                    "is a symbolic link in the output folder, and a run never writes through "
                    "one; remove it or use another output folder",
                )


def write_episode(
    result: EpisodeResult,
    out_dir: FilePath,
    title: str,
    info: dict[str, Any],
    plot: bool = True,
    scenery: Scenery | None = None,
) -> dict[str, FilePath]:
    """Write `log.csv`, `metrics.json` and (unless `plot` is False) `plot.png` into `out_dir`;
    the plot draws `scenery` (the backend's road) under the path."""
    make_folder(out_dir)
    files = {"log": out_dir / "log.csv", "metrics": out_dir / "metrics.json"}
    cols = result.log.columns()
    with files["log"].open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(cols)
        writer.writerows(zip(*(values.tolist() for values in cols.values()), strict=True))
    payload = {
        **info,
        "error": result.error,
        "events": result.log.events,
        "metrics": result.metrics,
    }
    files["metrics"].write_text(json.dumps(json_safe(payload), indent=2) + "\n")
    if plot:
        from localmotion.run.plot import plot_episode  # matplotlib loads only to draw

        files["plot"] = plot_episode(result, out_dir / "plot.png", title, scenery)
    return files
