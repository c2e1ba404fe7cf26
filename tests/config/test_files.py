"""Reading config files within limits: size, encoding, YAML aliases, nesting."""

from __future__ import annotations

from pathlib import Path

import pytest

from localmotion.config.files import MAX_CONFIG_BYTES, read_config_file
from localmotion.errors import InputFileError


def _read(tmp_path: Path, content: str | bytes, name: str = "run.yaml") -> dict:
    file = tmp_path / name
    if isinstance(content, bytes):
        file.write_bytes(content)
    else:
        file.write_text(content)
    return read_config_file(file)


def test_anchors_and_merge_keys_within_the_limit_still_work(tmp_path: Path) -> None:
    data = _read(
        tmp_path,
        "base: &car {max_speed_mps: 3, wheelbase_m: 0.4}\n"
        "scenario: {type: kinematic, vehicle: {<<: *car, type: bicycle}}\n"
        "also: *car\n",
    )
    assert data["scenario"]["vehicle"] == {
        "max_speed_mps": 3,
        "wheelbase_m": 0.4,
        "type": "bicycle",
    }
    assert data["also"] == {"max_speed_mps": 3, "wheelbase_m": 0.4}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a: &a [*a]\n", "a YAML alias refers to a value that contains it"),
        (
            "a: &a {k0: 1, k1: 1, k2: 1, k3: 1, k4: 1, k5: 1, k6: 1, k7: 1, k8: 1}\n"
            + "".join(
                f"{b}: &{b} {{<<: [{', '.join([f'*{a}'] * 9)}]}}\n"
                for a, b in zip("abcdefg", "bcdefgh", strict=True)
            ),
            "expands to more than 200,000 values",
        ),
        ("a: " + "[" * 60 + "]" * 60 + "\n", "nested more than 50 levels deep"),
        ("a: " + "[" * 2000 + "]" * 2000 + "\n", "not valid YAML"),
    ],
    ids=["recursive", "merge_key_bomb", "deep", "deeper_than_libyaml"],
)
def test_yaml_that_would_blow_up_is_refused_naming_the_file(
    tmp_path: Path, text: str, message: str
) -> None:
    with pytest.raises(InputFileError) as info:
        _read(tmp_path, text)
    assert str(info.value).startswith(f"{tmp_path / 'run.yaml'}: ") and message in str(info.value)


def test_deep_toml_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="nested more than 50 levels deep"):
        _read(tmp_path, "a = " + "[" * 5000 + "]" * 5000 + "\n", "run.toml")


def test_size_limit_and_encodings(tmp_path: Path) -> None:
    assert _read(tmp_path, "\ufeffseed: 3\n".encode()) == {"seed": 3}  # a BOM is fine
    with pytest.raises(InputFileError, match=r"not UTF-8 text \(byte b'\\xfe' at line 1\)"):
        _read(tmp_path, b"seed: 3 # \xfe\n", "run.toml")
    (tmp_path / "big.yaml").write_text("#" * MAX_CONFIG_BYTES + "\n")
    with pytest.raises(InputFileError, match=r"is larger than the limit of 1,048,576 bytes"):
        read_config_file(tmp_path / "big.yaml")
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(InputFileError, match=r"folder\.yaml: not a regular file"):
        read_config_file(tmp_path / "folder.yaml")
    with pytest.raises(InputFileError, match=r"unknown config format '\.json'"):
        read_config_file(tmp_path / "run.json")
