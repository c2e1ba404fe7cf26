"""The plugin registry: discovery, names, blocking and bad registrations."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Literal

import pytest
from localmotion_plugins.pure_pursuit import PurePursuit

import localmotion
from localmotion.backends.kinematic import KinematicBackend
from localmotion.control import PursuitConfig
from localmotion.plugins import (
    UnknownNameError,
    backends,
    controllers,
    register_plugin,
)
from localmotion.plugins.manager import plugin_manager, plugin_problems, unregister_plugin
from localmotion.testing import check_controller

BUILT_IN = {"pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit"}


def test_built_in_plugins_come_from_entry_points() -> None:
    assert set(controllers().names()) >= BUILT_IN
    assert "kinematic" in backends().names()
    dists = {dist.project_name for _, dist in plugin_manager().list_plugin_distinfo()}
    assert "localmotion" in dists
    assert controllers().get("pure_pursuit").plugin == "pure_pursuit"


def test_unknown_name_suggests_the_closest_and_lists_installed() -> None:
    with pytest.raises(UnknownNameError) as err:
        controllers().get("pure_persuit")
    message = str(err.value)
    assert "Did you mean 'pure_pursuit'?" in message
    for name in BUILT_IN:
        assert name in message
    with pytest.raises(
        UnknownNameError, match=r"Unknown backend 'kinematik'\. Did you mean 'kinematic'"
    ):
        backends().get("kinematik")


@pytest.mark.parametrize("name", sorted(controllers().names()))
def test_every_registered_controller_passes_the_conformance_check(name: str) -> None:
    check_controller(name)


class _Broken:
    """A controller whose Config is not a ControllerConfig."""

    Config = dict


class _Twin(PurePursuit):
    class Config(PursuitConfig):
        type: Literal["pure_pursuit"] = "pure_pursuit"


class _BadPlugin:
    def __init__(self, cls: type) -> None:
        self.cls = cls

    @localmotion.hookimpl
    def localmotion_register_controllers(self, register) -> None:
        register(self.cls)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (_Broken, "must be a subclass of ControllerConfig"),
        (_Twin, "already registered by plugin 'pure_pursuit'"),
    ],
)
def test_bad_registrations_name_the_plugin_and_leave_it_out(cls: type, message: str) -> None:
    register_plugin(_BadPlugin(cls), name="bad-plugin")
    try:
        assert controllers().get("pure_pursuit").cls is PurePursuit  # the others still work
        (problem,) = plugin_problems()
    finally:
        unregister_plugin("bad-plugin")
    assert problem.startswith(
        "plugin 'bad-plugin' registers no controller: localmotion_register_controllers raised "
        "PluginError: "
    )
    assert message in problem


class _Raising:
    @localmotion.hookimpl
    def localmotion_register_backends(self, register) -> None:
        raise RuntimeError("no licence server")


def test_a_hook_that_raises_leaves_its_plugin_out_and_is_reported_once() -> None:
    register_plugin(_Raising(), name="raising")
    try:
        assert "kinematic" in backends() and "kinematic" in backends()
        assert plugin_problems() == [
            "plugin 'raising' registers no backend: localmotion_register_backends raised "
            "RuntimeError: no licence server"
        ]
    finally:
        unregister_plugin("raising")


def test_a_plugin_that_fails_to_import_is_named_once_and_the_commands_work(
    tmp_path: Path,
) -> None:
    info = tmp_path / "broken-1.0.dist-info"
    info.mkdir()
    (tmp_path / "broken_plugin.py").write_text("import no_such_module_at_all\n")
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[localmotion]\nbroken = broken_plugin\n")
    paths = [str(tmp_path), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}
    for command in (["controllers"], ["run", "-o", str(tmp_path / "out"), "--no-plot"]):
        done = subprocess.run(
            [sys.executable, "-m", "localmotion", *command],
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0, done.stderr
        assert done.stderr.strip().splitlines() == [
            "warning: plugin 'broken' (broken_plugin) is not loaded: it raised "
            "ModuleNotFoundError: No module named 'no_such_module_at_all'"
        ]
    assert "pure_pursuit" in done.stdout or (tmp_path / "out" / "metrics.json").is_file()


def test_misspelt_hook_is_caught() -> None:
    class Misspelt:
        @localmotion.hookimpl
        def localmotion_register_controller(self, register) -> None:  # missing "s"
            """Not a hook."""

    with pytest.raises(Exception, match="unknown hook"):
        register_plugin(Misspelt(), name="misspelt")
    unregister_plugin("misspelt")


def test_environment_variable_blocks_plugins() -> None:
    code = "from localmotion.plugins import controllers; print(','.join(controllers().names()))"
    env = {**os.environ, "LOCALMOTION_BLOCK_PLUGINS": "pure_pursuit_circle, adaptive_pure_pursuit"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    names = out.stdout.strip().split(",")
    assert "pure_pursuit" in names
    assert "pure_pursuit_circle" not in names and "adaptive_pure_pursuit" not in names


def test_loading_is_lazy() -> None:
    code = (
        "import sys, localmotion, localmotion.plugins;"
        "print(any(m.startswith('localmotion_plugins.') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_backends_build_and_report_a_vehicle() -> None:
    backend = backends().get("kinematic").cls()
    assert isinstance(backend, KinematicBackend)
    assert backend.vehicle.kind == "bicycle"


@pytest.mark.parametrize(
    ("doc", "summary"), [(None, ""), ("  \n  ", ""), ("\n  Drives.\n  More.", "Drives.")]
)
def test_a_summary_is_the_docstring_s_first_line_or_nothing(doc: str | None, summary: str) -> None:
    """A blank docstring gives an empty summary (it raised IndexError)."""
    from pydantic import BaseModel

    from localmotion.plugins.registry import Entry

    owner = type("Documented", (), {"__doc__": doc})
    assert Entry("documented", owner, BaseModel, "tests").summary == summary
