"""Stage `published`: the figures others published on a real data set, as a table of the run, so a
report sets them beside ours (`datasets/reference/real_published.csv`)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from schemas.errors import InputError
from stages.common.parquet_io import write_table


def published_figures(out_dir: Path, inputs: dict, *, dataset: str) -> dict:
    """`tables/real_published.parquet`: the reference rows of `dataset` (bts3, mit-push)."""
    [path] = inputs["published"]
    rows = pd.read_csv(path)
    if "dataset" not in rows.columns:
        raise InputError("no column 'dataset'", source=path, field="dataset")
    chosen = rows[rows["dataset"] == dataset].drop(columns="dataset").reset_index(drop=True)
    write_table(chosen, out_dir / "tables" / "real_published.parquet", "real_published")
    return {"figures": len(chosen)}
