"""Every user error survives pickling (a worker process sends it to the one that reports it)."""

from __future__ import annotations

import pickle

import pytest

from localmotion.backends.sumo.errors import SumoInputError, SumoStartError
from localmotion.errors import (
    ControllerError,
    DiskFullError,
    InputFileError,
    LocalmotionError,
    MissingExtraError,
)

ERRORS = [
    SumoInputError("route.edges", "e9", "is not in the network", "use edges of net.xml", ["e1"]),
    InputFileError("paths.csv", "line 3: not a number"),
    MissingExtraError("the SUMO backend", "sumo", "libsumo"),
    ControllerError("mine", "compute", "raised ValueError: no"),
    DiskFullError("results.jsonl: no space left on device"),
    SumoStartError("sumo: Error: no edge 'x'"),
]


@pytest.mark.parametrize("error", ERRORS, ids=lambda e: type(e).__name__)
def test_a_user_error_pickles_as_its_type_message_and_fields(error: LocalmotionError) -> None:
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is type(error)
    assert str(again) == str(error)
    assert vars(again) == vars(error)
