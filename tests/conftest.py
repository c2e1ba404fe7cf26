"""Shared test fixtures and the hypothesis profiles.

Hypothesis runs the derandomised `ci` profile unless `HYPOTHESIS_PROFILE` names another:
`fresh` draws new random examples each run, as many as `ci`; `nightly` ten times as many (see
docs/about-docs.md, "Property-based tests").
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from localmotion.geometry import Path
from localmotion.plugins import controllers

# Every run draws the same examples (derandomize) and nothing is read from or saved to a
# `.hypothesis/` database, so a failure found once on some machine cannot replay in CI only.
# No profile has a deadline or the too-slow health check: a loaded machine must not fail a test.
LOAD_PROOF = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("ci", derandomize=True, database=None, max_examples=100, **LOAD_PROOF)
# New random examples every run and no database: what `ci` would meet with other seeds.
settings.register_profile("fresh", database=None, max_examples=100, **LOAD_PROOF)
# Random examples, ten times as many; a failure is saved to the local database and replayed.
settings.register_profile("nightly", max_examples=1000, **LOAD_PROOF)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def controller_names() -> list[str]:
    """Every registered controller (built-in and installed third-party)."""
    return controllers().names()


@pytest.fixture
def cli_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """A CLI environment without plugin blocking."""
    monkeypatch.delenv("LOCALMOTION_BLOCK_PLUGINS", raising=False)


def recorded_track(rng: np.random.Generator) -> tuple[Path, Path]:
    """(A recording, the line it recorded): a 60 m S sampled every 0.5 m with 5 cm of noise,
    and at 15, 30 and 45 m twelve samples logged while the recorder stood still."""
    line = [(s, 3.0 * math.sin(s / 10.0)) for s in np.arange(0.0, 60.0, 0.5)]
    samples = [p for p in line for _ in range(12 if p[0] in (15.0, 30.0, 45.0) else 1)]
    noisy = np.asarray(samples) + rng.normal(0.0, 0.05, (len(samples), 2))
    return Path(noisy), Path(line)
