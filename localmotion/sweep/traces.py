"""Per-tick traces of a benchmark's episodes, columnar: Parquet files in `traces/`.

One row per episode: its `key` and one list column per logged quantity (float32), plus the
reference path (`path_x_m`, `path_y_m`). Rows are written in part files
(`traces/part-NNNNNN.parquet`), each closed after PART_ROWS episodes or PART_SECONDS, so a
killed run loses at most the traces of the part it had open (its records are in
`results.jsonl` regardless); such an unreadable part is moved aside to `….parquet.corrupt`
when the folder is next opened, and the run writes the traces it lost again. Every page is
written with its checksum and verified when read back, so damage is an error, never wrong
rows. Read them with pyarrow or pandas (`pandas.read_parquet("traces")`).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable, Mapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from localmotion.errors import InputFileError
from localmotion.sweep.episodes import PATH_COLUMNS, TRACE_COLUMNS, Trace
from localmotion.sweep.store import CORRUPT_SUFFIX

TRACE_DIR = "traces"
PART_ROWS = 2000  # episodes per part file
PART_SECONDS = 30.0  # a part is closed at least this often [s]
GROUP_ROWS = 256  # episodes per row group
# The float columns' values as Parquet names them (a list's compliant nesting), written split
# by byte stream and without a dictionary: a third of the time and half the bytes of a
# dictionary per column, which distinct floats fill to no use.
FLOAT_LEAVES = [f"{name}.list.element" for name in (*TRACE_COLUMNS, *PATH_COLUMNS)]


def _pyarrow() -> tuple[Any, Any]:
    """pyarrow and pyarrow.parquet, imported on first use (they take a while to load)."""
    import pyarrow
    import pyarrow.parquet

    return pyarrow, pyarrow.parquet


def _schema(pa: Any) -> Any:
    columns = [(name, pa.list_(pa.float32())) for name in (*TRACE_COLUMNS, *PATH_COLUMNS)]
    return pa.schema([("key", pa.string()), *columns])


def _parts(folder: FilePath) -> list[FilePath]:
    return sorted((folder / TRACE_DIR).glob("part-*.parquet"))


class TraceStore:
    """Writes episode traces into part files under `folder/traces`.

    `set_aside`: the unreadable part files (cut off by a killed run) moved to `.corrupt`.
    """

    def __init__(self, folder: FilePath) -> None:
        self._pa, self._pq = _pyarrow()
        self.dir = folder / TRACE_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        self.set_aside: list[FilePath] = []
        for part in _parts(folder):
            try:
                self._pq.ParquetFile(part).close()
            except (OSError, self._pa.ArrowException):
                target = part.with_name(part.name + CORRUPT_SUFFIX)
                part.rename(target)
                self.set_aside.append(target)
        names = [p.stem for p in _parts(folder)] + [p.name.split(".")[0] for p in self.set_aside]
        self._next = 1 + max((int(n.split("-")[1]) for n in names), default=0)
        self._schema = _schema(self._pa)
        self._rows: list[tuple[str, Trace]] = []
        self._writer: Any = None
        self._part_rows = 0
        self._opened_s = 0.0

    def add(self, key: str, trace: Mapping[str, Any]) -> None:
        """Queue one episode's trace (a `Trace`, or its columns by name); written in row
        groups, parts closed as they fill."""
        self._rows.append((key, Trace.of(trace)))
        if len(self._rows) >= GROUP_ROWS or self._part_due():
            self._flush()

    def _part_due(self) -> bool:
        return self._writer is not None and time.monotonic() - self._opened_s >= PART_SECONDS

    def _flush(self) -> None:
        if self._rows:
            if self._writer is None:
                path = self.dir / f"part-{self._next:06d}.parquet"
                self._next += 1
                self._writer = self._pq.ParquetWriter(
                    path,
                    self._schema,
                    compression="zstd",
                    use_dictionary=False,
                    use_byte_stream_split=FLOAT_LEAVES,
                    use_compliant_nested_type=True,
                    write_page_checksum=True,  # verified on read: damage is an error
                )
                self._opened_s = time.monotonic()
            keys, traces = zip(*self._rows, strict=True)
            columns = [_key_column(self._pa, list(keys))]
            columns += _list_columns(self._pa, [trace.ticks for trace in traces])
            columns += _list_columns(self._pa, [trace.path for trace in traces])
            table = self._pa.Table.from_arrays(columns, schema=self._schema)
            self._writer.write_table(table)
            self._part_rows += len(self._rows)
            self._rows = []
        if self._writer is not None and (self._part_rows >= PART_ROWS or self._part_due()):
            self._close_part()

    def _close_part(self) -> None:
        self._writer.close()
        self._writer = None
        self._part_rows = 0

    def close(self) -> None:
        """Write what is queued and close the open part (safe to call more than once)."""
        self._flush()
        if self._writer is not None:
            self._close_part()


def trace_keys(folder: FilePath) -> set[str]:
    """The keys of every trace that `folder/traces` holds (its readable parts' key columns)."""
    pa, pq = _pyarrow()
    keys: set[str] = set()
    for part in _parts(folder):
        with contextlib.suppress(OSError, pa.ArrowException):  # set aside when next opened
            keys.update(_verified(pq, part).read(columns=["key"]).column("key").to_pylist())
    return keys


def _verified(pq: Any, part: FilePath) -> Any:
    """`part` opened to verify each page's checksum as it is read."""
    return pq.ParquetFile(part, page_checksum_verification=True)


def read_traces(folder: FilePath, keys: Iterable[str]) -> dict[str, dict[str, np.ndarray]]:
    """The traces of the episodes `keys` that `folder/traces` holds: key -> column -> array.

    Reads only the key column of each part, then the row groups that hold matching rows; a
    page whose checksum does not match is an `InputFileError` naming its part.
    """
    wanted = set(keys)
    if not wanted or not (folder / TRACE_DIR).is_dir():
        return {}
    pa, pq = _pyarrow()
    found: dict[str, dict[str, np.ndarray]] = {}
    for part in _parts(folder):
        try:
            _read_part(pa, _verified(pq, part), wanted, found)
        except (OSError, pa.ArrowException) as exc:
            raise InputFileError(
                part,
                f"damaged ({' '.join(str(exc).split())}); delete it and run the benchmark "
                "again to write its traces anew",
            ) from None
    return found


def _read_part(
    pa: Any, file: Any, wanted: set[str], found: dict[str, dict[str, np.ndarray]]
) -> None:
    """Add the traces of `wanted` keys that the part `file` holds to `found`."""
    part_keys = file.read(columns=["key"]).column("key").to_pylist()
    rows = [i for i, key in enumerate(part_keys) if key in wanted and key not in found]
    if rows:
        groups, local = _row_groups(file, rows)
        table = file.read_row_groups(groups).take(_numpy_array(pa, np.asarray(local, np.int64)))
        keys_read = table.column("key").to_pylist()
        names = (*TRACE_COLUMNS, *PATH_COLUMNS)
        columns = {name: _lists_as_numpy(table.column(name).combine_chunks()) for name in names}
        for row, key in enumerate(keys_read):
            found[key] = {name: columns[name][row] for name in names}


def _row_groups(file: Any, rows: list[int]) -> tuple[list[int], list[int]]:
    """The row groups of a Parquet file that hold `rows` (ascending file row numbers), and
    the rows' numbers within those groups read one after another."""
    sizes = [file.metadata.row_group(g).num_rows for g in range(file.num_row_groups)]
    starts = np.cumsum([0, *sizes])
    group_of = np.searchsorted(starts, rows, side="right") - 1
    groups = sorted(set(group_of.tolist()))
    offset = dict(zip(groups, np.cumsum([0, *(sizes[g] for g in groups)]).tolist(), strict=False))
    local = [offset[int(g)] + row - int(starts[g]) for row, g in zip(rows, group_of, strict=True)]
    return groups, local


# Arrays are built from their buffers: `pyarrow.array` imports pandas on its first call when
# pandas is installed (0.5 s), and converts Python floats one by one (0.75 µs each).
def _numpy_array(pa: Any, values: np.ndarray) -> Any:
    """A pyarrow array of a 1-D numpy array of fixed width; NaN is a null for floats."""
    valid = ~np.isnan(values) if values.dtype.kind == "f" else None
    if valid is None or valid.all():
        bitmap = None
    else:
        bitmap = pa.py_buffer(np.packbits(valid, bitorder="little"))
    kind = pa.from_numpy_dtype(values.dtype)
    return pa.Array.from_buffers(kind, len(values), [bitmap, pa.py_buffer(values)])


def _offsets(lengths: list[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)


def _list_columns(pa: Any, tables: list[np.ndarray]) -> list[Any]:
    """One list<float32> column per row of the tables, an episode's table each (its columns'
    values in rows of equal length; NaN is a null)."""
    joined = np.ascontiguousarray(np.concatenate(tables, axis=1))  # each row one buffer
    offsets = _numpy_array(pa, _offsets([table.shape[1] for table in tables]))
    return [pa.ListArray.from_arrays(offsets, _numpy_array(pa, row)) for row in joined]


def _key_column(pa: Any, keys: list[str]) -> Any:
    """A string column of `keys`."""
    encoded = [key.encode() for key in keys]
    offsets = pa.py_buffer(_offsets([len(key) for key in encoded]))
    return pa.Array.from_buffers(
        pa.string(), len(keys), [None, offsets, pa.py_buffer(b"".join(encoded))]
    )


def _as_numpy(array: Any, dtype: type) -> np.ndarray:
    """A fixed-width pyarrow array's values as numpy (float nulls as NaN), read from its
    buffers (`Array.to_numpy` imports pandas too)."""
    validity, data = array.buffers()[:2]
    window = slice(array.offset, array.offset + len(array))
    values = np.frombuffer(data, dtype=dtype)[window]
    if array.null_count:
        valid = np.unpackbits(np.frombuffer(validity, np.uint8), bitorder="little")[window]
        values = np.where(valid.astype(bool), values, np.nan)
    return values


def _lists_as_numpy(column: Any) -> list[np.ndarray]:
    """The rows of a list<float32> column as float arrays (nulls as NaN)."""
    offsets = _as_numpy(column.offsets, np.int32)
    values = _as_numpy(column.values, np.float32).astype(float)
    return [values[offsets[i] : offsets[i + 1]] for i in range(len(column))]
