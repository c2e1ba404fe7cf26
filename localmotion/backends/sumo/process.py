"""Starting SUMO (libsumo in this process, or a SUMO subprocess over TraCI) and, when it
refuses, finding SUMO's own one-line reason."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path as FilePath
from types import ModuleType

from localmotion.backends.sumo.errors import SumoInputError, SumoStartError, import_sumo
from localmotion.backends.sumo.inputs import Inputs
from localmotion.backends.sumo.options import sumo_binary
from localmotion.backends.sumo.scenario import SumoScenario

TRACI_RETRIES = 10  # seconds traci waits for SUMO to accept its connection


def sumo_command(scenario: SumoScenario, inputs: Inputs, seed: int, error_log: str) -> list[str]:
    """SUMO's command line for `scenario` (plain `sumo`; the GUI adds its own options)."""
    options = scenario.sumo
    cmd = [sumo_binary(scenario.gui)]
    cmd += ["-c", str(inputs.sumocfg)] if inputs.sumocfg else []
    cmd += ["--net-file", str(inputs.net_file)]
    if inputs.routes_files:
        cmd += ["--route-files", ",".join(map(str, inputs.routes_files))]
    if inputs.additional_files:
        cmd += ["--additional-files", ",".join(map(str, inputs.additional_files))]
    return [
        *cmd,
        "--step-length",
        f"{options.step_length_s}",
        "--seed",
        str(options.seed if options.seed is not None else seed),
        "--collision.action",
        "warn",
        "--collision.check-junctions",
        "true",
        "--no-step-log",
        "true",
        "--error-log",
        error_log,
        *([] if options.warnings else ["--no-warnings", "true"]),
        *options.extra_args,
    ]


def start_sumo(scenario: SumoScenario, inputs: Inputs, seed: int) -> ModuleType:
    """Start SUMO on `scenario` and return the libsumo/traci module driving it, or raise a
    `SumoStartError` with SUMO's own reason."""
    if scenario.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SumoInputError(
            "gui",
            True,
            "needs a display, and none is set (DISPLAY)",
            "run without --gui, or where a display exists",
        )
    traci = scenario.uses_traci
    module = import_sumo("traci" if traci else "libsumo")
    with tempfile.TemporaryDirectory(prefix="localmotion-sumo-") as tmp:
        error_log, stderr_log = os.path.join(tmp, "errors.txt"), os.path.join(tmp, "stderr.txt")
        cmd = sumo_command(scenario, inputs, seed, error_log)
        # traci retries its connection for a minute if SUMO quits: check the options first.
        probe = list(cmd)  # without the GUI's own options, which plain sumo refuses
        refused = _diagnose(probe, tmp) if traci else ""
        if scenario.gui:
            cmd += ["--start", "true", "--quit-on-end", "true"]
        try:
            if refused:
                raise RuntimeError(refused)
            if traci:
                module.start(cmd, numRetries=TRACI_RETRIES, stdout=subprocess.DEVNULL)
            else:
                with _stderr_to(stderr_log):
                    module.start(cmd)
        except Exception as exc:
            with contextlib.suppress(Exception):
                module.close()
            reason = refused or _first_error(error_log) or _first_error(stderr_log)
            raise SumoStartError(
                f"SUMO did not start: {reason or _diagnose(probe, tmp) or exc}; check net_file, "
                "routes_files, additional_files and sumo.extra_args"
            ) from None
        if not traci and scenario.sumo.warnings:
            with contextlib.suppress(OSError):
                sys.stderr.write(FilePath(stderr_log).read_text(errors="replace"))
    return module


@contextlib.contextmanager
def _stderr_to(file: str) -> Iterator[None]:
    """Send this process's stderr (file descriptor 2, where libsumo writes) to `file`."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(file, "wb") as sink:
            os.dup2(sink.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _diagnose(cmd: list[str], tmp: str) -> str:
    """SUMO's own complaint about `cmd`, from a subprocess that only parses the options."""
    probe = [sumo_binary(False), *cmd[1:], "--save-configuration", os.path.join(tmp, "p.cfg")]
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        done = subprocess.run(probe, capture_output=True, text=True, timeout=60)
        log = os.path.join(tmp, "probe.txt")
        FilePath(log).write_text(done.stderr + done.stdout)
        return _first_error(log)
    return ""


def _first_error(error_log: str) -> str:
    """SUMO's first error message in its error log, on one line."""
    try:
        text = FilePath(error_log).read_text(errors="replace")
    except OSError:
        return ""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for k, line in enumerate(lines):
        if line.startswith("Error:"):
            rest = [m for m in lines[k + 1 : k + 2] if not m.startswith(("Error:", "Warning:"))]
            return " ".join([line.removeprefix("Error:").strip(), *rest])
    return ""
