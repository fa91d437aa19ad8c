"""Parquet tables: exact round trips, schema checks on write and read, atomic replacement."""

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from schemas.errors import InputError
from schemas.tables import TABLES, table_schema
from stages.common import parquet_io
from stages.common.parquet_io import read_table, write_table


def sample(name: str, n: int = 5) -> pa.Table:
    """A table of ``n`` distinct, awkward-enough rows of the schema ``name``."""
    schema = table_schema(name)
    rng = np.random.default_rng(0)
    columns = []
    for f in schema:
        if pa.types.is_integer(f.type):
            values = np.arange(n) - 2
        elif pa.types.is_floating(f.type):
            values = rng.normal(size=n) * 1e3
        elif pa.types.is_boolean(f.type):
            values = np.arange(n) % 2 == 0
        else:
            values = [f"{f.name}-{i}-é" for i in range(n)]
        columns.append(pa.array(values, type=f.type))
    return pa.Table.from_arrays(columns, schema=schema)


def files_in(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("name", sorted(TABLES))
def test_dataframe_round_trip_is_exact(tmp_path, name):
    frame = sample(name).to_pandas()
    path = write_table(frame, tmp_path / f"{name}.parquet", name)
    pd.testing.assert_frame_equal(read_table(path, name), frame, check_exact=True)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_arrow_round_trip_is_exact_and_keeps_units(tmp_path, name):
    table = sample(name)
    path = tmp_path / "t.parquet"
    write_table(table, path, name)
    assert pq.read_table(path).equals(table)
    stored = pq.read_schema(path)
    for f in table_schema(name):
        assert stored.field(f.name).metadata == f.metadata
    assert stored.metadata[b"table"] == name.encode()


def test_write_conforms_order_and_safe_types(tmp_path):
    frame = sample("prediction_errors").to_pandas()
    frame = frame[list(reversed(frame.columns))].astype({"fold": "int64", "trial": "int16"})
    frame.index = [10, 11, 12, 13, 14]
    path = write_table(frame, tmp_path / "e.parquet", "prediction_errors")
    assert pq.read_schema(path).names == table_schema("prediction_errors").names
    back = read_table(path, "prediction_errors")
    assert back["fold"].dtype == np.int32
    assert back["trial"].tolist() == frame["trial"].tolist()
    assert back.index.equals(pd.RangeIndex(5))


def test_empty_dataframe_writes_an_empty_table(tmp_path):
    frame = pd.DataFrame(columns=table_schema("push_results").names)
    path = write_table(frame, tmp_path / "r.parquet", "push_results")
    back = read_table(path, "push_results")
    assert len(back) == 0 and list(back.columns) == table_schema("push_results").names


@pytest.mark.parametrize(
    "column, values, match",
    [
        ("trial", [2**40] * 5, "does not cast"),
        ("trial", [0.5] * 5, "has type double"),
        ("E_av", ["1.0"] * 5, "has type"),
        ("predictor", [1] * 5, "has type int64"),
    ],
)
def test_write_refuses_uncastable_column_naming_path_and_column(tmp_path, column, values, match):
    frame = sample("prediction_errors").to_pandas()
    frame[column] = values
    path = tmp_path / "bad.parquet"
    with pytest.raises(InputError, match=match) as caught:
        write_table(frame, path, "prediction_errors")
    assert "bad.parquet" in str(caught.value) and f"'{column}'" in str(caught.value)
    assert files_in(tmp_path) == []


def test_write_refuses_missing_and_extra_columns(tmp_path):
    frame = sample("trials").to_pandas()
    with pytest.raises(InputError, match="missing column") as caught:
        write_table(frame.drop(columns="max_tilt"), tmp_path / "trials.parquet", "trials")
    assert "trials.parquet" in str(caught.value) and "'max_tilt'" in str(caught.value)
    with pytest.raises(InputError, match="not in table") as caught:
        write_table(frame.assign(colour="red"), tmp_path / "trials.parquet", "trials")
    assert "trials.parquet" in str(caught.value) and "'colour'" in str(caught.value)


def write_raw(path, table: pa.Table):
    pq.write_table(table, path)
    return path


@pytest.mark.parametrize(
    "change, column, match",
    [
        (lambda t: t.drop_columns(["E_f"]), "E_f", "missing column"),
        (lambda t: t.set_column(t.schema.get_field_index("fold"), "fold", t["fold"].cast(pa.float64())), "fold",
         "double"),
        (lambda t: t.set_column(t.schema.get_field_index("E_av"), "E_av", t["E_av"].cast(pa.string())), "E_av",
         "string"),
        (lambda t: t.append_column("comment", pa.array(["x"] * len(t))), "comment", "not in table"),
    ],
)
def test_read_refuses_wrong_schema_naming_file_and_field(tmp_path, change, column, match):
    path = write_raw(tmp_path / "errors.parquet", change(sample("prediction_errors")))
    with pytest.raises(InputError, match=match) as caught:
        read_table(path, "prediction_errors")
    assert "errors.parquet" in str(caught.value) and f"'{column}'" in str(caught.value)
    assert caught.value.field == column


def test_read_accepts_wider_types_of_the_same_kind(tmp_path):
    table = sample("prediction_errors")
    table = table.set_column(table.schema.get_field_index("fold"), "fold", table["fold"].cast(pa.int64()))
    table = table.set_column(table.schema.get_field_index("predictor"), "predictor",
                             table["predictor"].cast(pa.large_string()))
    frame = read_table(write_raw(tmp_path / "errors.parquet", table), "prediction_errors")
    assert frame["fold"].tolist() == sample("prediction_errors")["fold"].to_pylist()


def test_read_accepts_another_column_order(tmp_path):
    table = sample("push_results")
    path = write_raw(tmp_path / "r.parquet", table.select(list(reversed(table.column_names))))
    pd.testing.assert_frame_equal(read_table(path, "push_results"), table.to_pandas())


def test_read_refuses_a_file_that_is_not_parquet(tmp_path):
    path = tmp_path / "notes.parquet"
    path.write_text("hello, not parquet\n")
    with pytest.raises(InputError, match="not a Parquet file") as caught:
        read_table(path, "trials")
    assert "notes.parquet" in str(caught.value)


def test_read_refuses_a_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file") as caught:
        read_table(tmp_path / "absent.parquet", "trials")
    assert "absent.parquet" in str(caught.value)


def test_write_replaces_atomically_and_leaves_no_temp_file(tmp_path):
    path = tmp_path / "out" / "steps.parquet"
    write_table(sample("push_steps", 3), path, "push_steps")
    write_table(sample("push_steps", 7), path, "push_steps")
    assert files_in(path.parent) == ["steps.parquet"]
    assert len(read_table(path, "push_steps")) == 7


def test_failed_write_keeps_the_old_file_and_removes_the_temp_file(tmp_path, monkeypatch):
    path = tmp_path / "steps.parquet"
    write_table(sample("push_steps", 3), path, "push_steps")
    before = path.read_bytes()

    def fail_midway(table, where, **kwargs):
        where.write(b"PAR1 partial")
        raise OSError("disk full")

    monkeypatch.setattr(parquet_io.pq, "write_table", fail_midway)
    with pytest.raises(OSError, match="disk full"):
        write_table(sample("push_steps", 9), path, "push_steps")
    assert files_in(tmp_path) == ["steps.parquet"]
    assert path.read_bytes() == before


def test_a_flipped_bit_in_a_data_page_is_refused_never_read_as_other_values(tmp_path):
    path = write_table(sample("trials", 200), tmp_path / "trials.parquet", "trials")
    original, data = read_table(path, "trials"), path.read_bytes()
    row_group = pq.ParquetFile(path).metadata.row_group(0)
    spans = [(c.data_page_offset, c.data_page_offset + c.total_compressed_size)
             for c in (row_group.column(i) for i in range(row_group.num_columns))]
    positions = [start + (end - start) * k // 4 for start, end in spans for k in range(1, 4)]
    refused = 0
    for position in positions:
        damaged = bytearray(data)
        damaged[position] ^= 0x10
        path.write_bytes(bytes(damaged))
        try:
            read = read_table(path, "trials")
        except InputError as error:
            assert "trials.parquet" in str(error)
            refused += 1
        else:
            pd.testing.assert_frame_equal(read, original)  # a flip the file can tell is harmless
    assert refused >= len(positions) // 2
