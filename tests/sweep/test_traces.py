"""Traces written to Parquet read back as written: float32 values, None as NaN, every row of
every row group."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from localmotion.errors import InputFileError
from localmotion.sweep.episodes import TRACE_COLUMNS
from localmotion.sweep.traces import GROUP_ROWS, PART_ROWS, PATH_COLUMNS, TraceStore, read_traces


def _trace(k: int) -> dict[str, list[float | None]]:
    values: list[float | None] = [k + 0.1 * i for i in range(5)]
    values[k % 5] = None  # a non-finite value, stored as null
    return {name: values for name in (*TRACE_COLUMNS, *PATH_COLUMNS)}


def test_traces_read_back_as_written(tmp_path: Path) -> None:
    count = GROUP_ROWS + 7  # one full row group and a part of the next
    store = TraceStore(tmp_path)
    for k in range(count):
        store.add(f"key-{k}", _trace(k))
    store.close()
    found = read_traces(tmp_path, [f"key-{k}" for k in range(count)])
    assert len(found) == count
    for k in (0, GROUP_ROWS - 1, GROUP_ROWS, count - 1):
        wanted = np.array([np.nan if v is None else v for v in _trace(k)["x_m"]], np.float32)
        for name in (*TRACE_COLUMNS, *PATH_COLUMNS):
            np.testing.assert_array_equal(found[f"key-{k}"][name], wanted.astype(float))


def test_a_few_traces_are_found_in_their_row_groups_and_parts(tmp_path: Path) -> None:
    count = PART_ROWS + GROUP_ROWS + 7  # two part files, several row groups each
    store = TraceStore(tmp_path)
    for k in range(count):
        store.add(f"key-{k}", _trace(k))
    store.close()
    assert len(list((tmp_path / "traces").glob("part-*.parquet"))) == 2
    picked = [3, GROUP_ROWS + 5, 2 * GROUP_ROWS + 1, PART_ROWS + 2, count - 1]
    found = read_traces(tmp_path, [f"key-{k}" for k in picked] + ["no-such-key"])
    assert sorted(found) == sorted(f"key-{k}" for k in picked)
    for k in picked:
        wanted = [np.nan if v is None else v for v in _trace(k)["y_m"]]
        np.testing.assert_allclose(found[f"key-{k}"]["y_m"], wanted, rtol=1e-6)


def test_float_columns_are_split_by_byte_stream_without_a_dictionary(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    store = TraceStore(tmp_path)
    for k in range(3):
        store.add(f"key-{k}", _trace(k))
    store.close()
    (part,) = (tmp_path / "traces").glob("part-*.parquet")
    group = pq.ParquetFile(part).metadata.row_group(0)
    for i in range(group.num_columns):
        column = group.column(i)
        if column.path_in_schema == "key":
            continue
        assert "BYTE_STREAM_SPLIT" in column.encodings, column.path_in_schema
        assert not {"PLAIN_DICTIONARY", "RLE_DICTIONARY"} & set(column.encodings)


def test_a_trace_of_any_memory_layout_reads_back(tmp_path: Path) -> None:
    from localmotion.sweep.episodes import Trace

    ticks = np.arange(len(TRACE_COLUMNS) * 4, dtype=np.float32).reshape(4, -1).T  # F order
    path = np.asfortranarray(np.array([[0.0, 1.0, 2.0], [5.0, np.nan, 7.0]], np.float32))
    store = TraceStore(tmp_path)
    store.add("key", Trace(ticks, path))
    store.close()
    found = read_traces(tmp_path, ["key"])["key"]
    for k, name in enumerate(TRACE_COLUMNS):
        np.testing.assert_array_equal(found[name], ticks[k])
    np.testing.assert_array_equal(found["path_y_m"], path[1])


def test_a_part_damaged_in_the_middle_is_an_error_not_wrong_rows(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    count = 2 * GROUP_ROWS
    store = TraceStore(tmp_path)
    for k in range(count):
        store.add(f"key-{k}", _trace(k))
    store.close()
    (part,) = (tmp_path / "traces").glob("part-*.parquet")
    written = pq.ParquetFile(part).read().to_pylist()
    chunk = pq.ParquetFile(part).metadata.row_group(1).column(1)  # x_m's values
    data = bytearray(part.read_bytes())
    data[chunk.data_page_offset + chunk.total_compressed_size * 3 // 4] ^= 0x01  # in its page
    part.write_bytes(bytes(data))
    assert pq.ParquetFile(part).read().to_pylist() != written  # read unverified: wrong rows
    with pytest.raises(InputFileError, match=r"part-000001\.parquet: damaged \(.*checksum"):
        read_traces(tmp_path, [f"key-{k}" for k in range(count)])
