"""Stage `extract-touch`: the touch recordings of imported real grasps as `tables/touch_grasps.parquet`
(and their counts, `touch_counts`), and `rerun/touch.rrd`, each grasp's electrodes as one bar chart per sensor along the `step` timeline."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from schemas.channels import TOUCH_TOPICS
from schemas.errors import InputError
from schemas.tables import TABLES
from stages.common.mcap_io import RecordingReader
from stages.common.parquet_io import write_table
from stages.common.rerun_log import Recording
from stages.grasp.bts3 import ELECTRODES, SENSORS

COLOURS = {True: (60, 180, 75), False: (230, 25, 75)}  # stable, slipped


def extract_touch(out_dir: Path, inputs: dict) -> dict:
    """`tables/touch_grasps.parquet` from `inputs["episodes"]` (touch recordings), and `rerun/touch.rrd`."""
    frames = [read_touch_recording(Path(path)) for path in sorted(inputs["episodes"])]
    table = pd.concat(frames, ignore_index=True)
    write_table(table, out_dir / "tables" / "touch_grasps.parquet", "touch_grasps")
    write_table(touch_counts(table), out_dir / "tables" / "touch_counts.parquet", "touch_counts")
    _record(out_dir / "rerun" / "touch.rrd", table)
    return {"grasps": len(table), "stable": int(table["stable"].sum()), "objects": int(table["object"].nunique())}


def touch_counts(table: pd.DataFrame) -> pd.DataFrame:
    """Per orientation and over all: grasps, stable, slipped, objects."""
    groups = [*table.groupby("orientation", sort=True), ("all", table)]
    return pd.DataFrame([{"orientation": name, "grasps": len(group), "stable": int(group["stable"].sum()),
                          "slipped": int((~group["stable"]).sum()), "objects": group["object"].nunique()}
                         for name, group in groups])


def read_touch_recording(path: Path) -> pd.DataFrame:
    """One row per grasp of a touch recording: its label beside its electrodes.

    Raises:
        InputError: a missing channel, or a grasp with a snapshot but no label (or the reverse).
    """
    reader = RecordingReader(path)
    reader.require(TOUCH_TOPICS)
    labels = {message["grasp"]: message for _, _, message in reader.messages("/touch/label")}
    rows = []
    for _, _, message in reader.messages("/touch/electrodes"):
        grasp = message["grasp"]
        if grasp not in labels:
            raise InputError(f"grasp {grasp} has electrodes but no label", source=path, field="/touch/label")
        sensors = message["sensors"]
        wrong = [s for s in SENSORS if len(sensors.get(s, ())) != ELECTRODES]
        if wrong:
            raise InputError(f"grasp {grasp}: sensor '{wrong[0]}' lacks its {ELECTRODES} electrodes", source=path,
                             field="/touch/electrodes")
        label = labels.pop(grasp)
        rows.append({"grasp": grasp, "object": label["object"], "orientation": label["orientation"],
                     "stable": label["stable"], "row": label["row"],
                     **{f"{s}_{k + 1}": float(v) for s in SENSORS for k, v in enumerate(sensors[s])}})
    if labels:
        raise InputError(f"grasp {next(iter(labels))} has a label but no electrodes", source=path,
                         field="/touch/electrodes")
    return pd.DataFrame(rows, columns=TABLES["touch_grasps"].names)


def _record(path: Path, table: pd.DataFrame) -> None:
    with Recording(path, "dexter", "touch") as rec:
        for step, row in enumerate(table.itertuples(index=False)):
            rec.set_time(step, float(step))
            values = row._asdict()
            for sensor in SENSORS:
                rec.bar_chart(f"touch/{sensor}", [values[f"{sensor}_{k}"] for k in range(1, ELECTRODES + 1)],
                              color=COLOURS[bool(row.stable)])
            rec.text("touch/log", f"{row.grasp}: {row.object}, {row.orientation}, "
                                  f"{'stable' if row.stable else 'slipped'}")
