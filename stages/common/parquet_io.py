"""Parquet files that always match their declared schema in ``schemas/tables.py``.

Writing conforms the data to the table's schema (column order, types, unit metadata) and replaces the
target atomically, so a reader never sees a half-written file and a failed write leaves the old file.
Reading checks the file against the same schema, so a stage fails on a stale or foreign file with a
message that names the file and the column, instead of failing later on a KeyError or a wrong dtype.
"""

import os
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from schemas.errors import InputError
from schemas.tables import table_schema
from stages.common.atomic import AtomicFile

# What pyarrow raises on a damaged file; a flipped byte in a column name of the footer surfaces
# as the name's failing to decode.
_ARROW_ERRORS = (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError, UnicodeDecodeError)


def _kind(type_: pa.DataType) -> str:
    if pa.types.is_integer(type_):
        return "integer"
    if pa.types.is_floating(type_):
        return "float"
    if pa.types.is_boolean(type_):
        return "bool"
    if pa.types.is_string(type_) or pa.types.is_large_string(type_) or pa.types.is_string_view(type_):
        return "string"
    return str(type_)


def _castable(source: pa.DataType, target: pa.DataType) -> bool:
    """Whether a column may be cast without changing its meaning: within a kind, or integer to float.

    Arrow itself would also parse strings into numbers or turn numbers into booleans; those casts hide
    upstream bugs, so they are refused here. A column of only nulls (e.g. the object column of an empty
    DataFrame) casts to anything.
    """
    return (
        pa.types.is_null(source)
        or _kind(source) == _kind(target)
        or (_kind(source), _kind(target)) == ("integer", "float")
    )


def conform(data: pd.DataFrame | pa.Table, name: str, source: str | os.PathLike | None = None) -> pa.Table:
    """Returns ``data`` as a table of exactly the schema ``name``: its columns, order, types and metadata.

    Args:
        data: the rows; a DataFrame's index is dropped.
        name: table name, a key of ``schemas.tables.TABLES``.
        source: what to name in errors, usually the file being written.

    Raises:
        InputError: a column is missing, extra, or of a type that does not safely cast (an integer
            out of range, a float to an integer, a string to a number, ...).
    """
    schema = table_schema(name)
    if isinstance(data, pd.DataFrame):
        try:
            data = pa.Table.from_pandas(data, preserve_index=False)
        except _ARROW_ERRORS as error:
            raise InputError(f"cannot convert the DataFrame to Arrow: {error}", source=source) from None
    extra = [column for column in data.column_names if column not in schema.names]
    if extra:
        raise InputError(f"column not in table '{name}'", source=source, field=extra[0])
    columns = []
    for target in schema:
        if target.name not in data.column_names:
            raise InputError(f"missing column of table '{name}'", source=source, field=target.name)
        column = data.column(target.name)
        if not _castable(column.type, target.type):
            raise InputError(f"column has type {column.type}, expected {target.type}", source=source, field=target.name)
        try:
            columns.append(column.cast(target.type, safe=True))
        except _ARROW_ERRORS as error:
            raise InputError(
                f"column does not cast to {target.type}: {error}", source=source, field=target.name
            ) from None
    return pa.Table.from_arrays(columns, schema=schema)


def write_table(data: pd.DataFrame | pa.Table, path: str | os.PathLike, name: str) -> Path:
    """Writes ``data`` as the Parquet table ``name`` at ``path``, atomically.

    The file carries the table's Arrow schema, so the units and descriptions of every column travel
    with the data, and a checksum of every data page, so that a damaged file is refused on read
    instead of giving other values.

    Args:
        data: the rows, as a DataFrame (index dropped) or an Arrow table.
        path: the file to write; its folder is created if missing; an existing file is replaced.
        name: table name, a key of ``schemas.tables.TABLES``.

    Returns:
        ``path`` as a Path.

    Raises:
        InputError: the data does not conform to the table's schema (see :func:`conform`).
    """
    path = Path(path)
    table = conform(data, name, source=path)
    with AtomicFile(path) as out:
        pq.write_table(table, out.file, compression="zstd", write_page_checksum=True)
    return path


def read_table(path: str | os.PathLike, name: str) -> pd.DataFrame:
    """Reads the Parquet table ``name`` from ``path``, after checking the file has its schema.

    Columns are returned in schema order whatever their order in the file. A column of the same
    kind but another width (``large_string`` written by pandas for ``string``, ``int64`` for
    ``int32``) is read and cast, as long as its values fit.

    Raises:
        InputError: the file is missing or is not Parquet, a data page fails its checksum, or a
            column is missing, extra, or of another kind than the schema says.
    """
    path = Path(path)
    schema = table_schema(name)
    if not path.is_file():
        raise InputError("no such file", source=path)
    try:
        found = pq.read_schema(path)
    except (*_ARROW_ERRORS, OSError) as error:
        raise InputError(f"not a Parquet file: {error}", source=path) from None
    extra = [column for column in found.names if column not in schema.names]
    if extra:
        raise InputError(f"column not in table '{name}'", source=path, field=extra[0])
    for expected in schema:
        if expected.name not in found.names:
            raise InputError(f"missing column of table '{name}'", source=path, field=expected.name)
        actual = found.field(expected.name).type
        if _kind(actual) != _kind(expected.type):
            raise InputError(f"column has type {actual}, expected {expected.type}", source=path, field=expected.name)
    try:
        table = pq.read_table(path, columns=schema.names, page_checksum_verification=True)
    except (*_ARROW_ERRORS, OSError) as error:
        raise InputError(f"unreadable Parquet file: {error}", source=path) from None
    return conform(table, name, source=path).to_pandas()
