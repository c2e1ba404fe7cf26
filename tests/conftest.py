"""Shared test fixtures and the hypothesis profiles.

Hypothesis runs the derandomised `ci` profile unless `HYPOTHESIS_PROFILE` names another:
`fresh` draws new random examples each run, as many as `ci`; `nightly` ten times as many (see
docs/about-docs.md, "Property-based tests").
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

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
