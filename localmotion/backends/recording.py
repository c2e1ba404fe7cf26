"""Animated GIF and MP4 files of an episode at its true speed (shared by every backend).

A recording keeps every `stride`-th control tick, the smallest stride that stays at or under
`max_fps`, so one frame stands for `stride · dt` seconds of simulated time.

- **MP4** plays at exactly 1 / (stride · dt) frames per second (imageio-ffmpeg).
- **GIF** stores each frame's delay in whole centiseconds. The delays are the differences of the
  frames' rounded start times, so a 66.7 ms step plays as 70, 60, 70 ms: the animation never
  drifts from simulated time by more than 5 ms, and it is exact whenever stride · dt is a
  multiple of 10 ms (0.02 s steps with stride 3 play as 60 ms frames). Pillow writes the file.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from localmotion.errors import ConfigError, InputFileError, import_extra

RECORD_SUFFIXES = (".gif", ".mp4")
DEFAULT_MAX_FPS = 10.0  # frame-rate cap of recordings drawn by localmotion [1/s]
_GIF_COLOURS = 255


def check_record_file(path: FilePath) -> FilePath:
    """`path` if its suffix is one the recorder writes, else a one-line error."""
    if path.suffix.lower() not in RECORD_SUFFIXES:
        raise ConfigError(
            f"--record {str(path)!r}: unknown suffix {path.suffix!r}; allowed: "
            f"{', '.join(RECORD_SUFFIXES)}"
        )
    return path


def frame_stride(step_s: float, max_fps: float = DEFAULT_MAX_FPS) -> int:
    """Ticks per frame: the smallest stride whose frame interval is at least 1 / max_fps."""
    return max(1, math.ceil(1.0 / (max_fps * step_s) - 1e-9))


def gif_delays_ms(frames: int, interval_s: float) -> list[int]:
    """Per-frame GIF delays [ms, multiples of 10] whose running sum tracks frames · interval."""
    starts_cs = [round(k * interval_s * 100.0) for k in range(frames + 1)]
    return [10 * max(1, b - a) for a, b in itertools.pairwise(starts_cs)]


class FrameWriter:
    """Collects the frames of one episode (RGB, H x W x 3, uint8) into `path` (.gif or .mp4)."""

    def __init__(self, path: FilePath, step_s: float, max_fps: float = DEFAULT_MAX_FPS) -> None:
        check_record_file(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputFileError(path, f"cannot create its folder ({exc.strerror})") from None
        self.path = path
        self.stride = frame_stride(step_s, max_fps)
        self.interval_s = self.stride * step_s  # simulated time per frame [s]
        self.frames = 0
        self._gif: list[Any] | None = None
        self._mp4: Any = None
        if path.suffix.lower() == ".mp4":
            self._mp4 = _mp4_writer(path, 1.0 / self.interval_s)
        else:
            self._gif = []

    def due(self, tick: int) -> bool:
        """Whether the frame after `tick` control steps belongs in the recording."""
        return tick % self.stride == 0

    def append(self, frame: np.ndarray) -> None:
        """Add one frame."""
        if self._mp4 is not None:
            self._mp4.append_data(frame)
        elif self._gif is not None:
            from PIL import Image

            image = Image.fromarray(np.ascontiguousarray(frame[..., :3]))
            self._gif.append(image.quantize(_GIF_COLOURS, method=Image.Quantize.FASTOCTREE))
        self.frames += 1

    def close(self) -> None:
        """Finish the file (safe to call more than once)."""
        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
        if self._gif:
            first, *rest = self._gif
            first.save(
                self.path,
                save_all=True,
                append_images=rest,
                duration=gif_delays_ms(len(self._gif), self.interval_s),
                loop=0,
            )
        self._gif = None


def _mp4_writer(path: FilePath, fps: float) -> Any:
    imageio = import_extra("imageio.v2", "MP4 recording", "video")
    import_extra("imageio_ffmpeg", "MP4 recording", "video")  # the ffmpeg imageio writes with
    # macro_block_size=2: any even frame size is kept (yuv420p needs even sizes).
    return imageio.get_writer(path, mode="I", fps=fps, macro_block_size=2)
