"""Stage `import-bts3`: the BTS3 grasps as Dexter touch recordings, `episodes/touch-bts3-ORIENTATION.mcap`.

Each grasp is one message on `/touch/electrodes` (the three sensors' 24 electrodes) and one on
`/touch/label` (object, orientation, stable), one second apart on the recording's clock: the data set
has no time stamps, only the order of its rows, which the grasp ids and the `row` field keep.
"""

from __future__ import annotations

import json
from pathlib import Path

from stages.common.mcap_io import RecordingWriter
from stages.grasp.bts3 import ELECTRODES, SENSORS, read_bts3

SNAPSHOT_NS = 1_000_000_000
"""Recording time between two grasps' snapshots."""


def grasp_id(orientation: str, row: int) -> str:
    """The id of a BTS3 grasp: its orientation and its row in the file (1: the first)."""
    return f"bts3-{orientation}-{row:04d}"


def import_bts3(out_dir: Path, inputs: dict, *, skipped: list[str]) -> dict:
    """One touch recording per BTS3 file of `inputs["files"]`; `skipped` names the files the flow
    left out as unreadable, kept in the recordings' metadata."""
    counts = {}
    for path in sorted(inputs["files"]):
        grasps = read_bts3(path)
        with RecordingWriter(out_dir / "episodes" / f"touch-bts3-{grasps.orientation.replace('_', '')}.mcap") as rec:
            rec.metadata("touch", {"source": "BTS3: BioTac SP grasp stability set (Zapata-Impata, Gil, Torres, 2018)",
                                   "file": Path(path).name, "orientation": grasps.orientation,
                                   "sensors": json.dumps(list(SENSORS)), "electrodes": str(ELECTRODES),
                                   "skipped": json.dumps(sorted(skipped))})
            for index, (object, stable, values) in enumerate(zip(grasps.objects, grasps.stable, grasps.electrodes)):
                grasp, t_ns = grasp_id(grasps.orientation, index + 1), index * SNAPSHOT_NS
                rec.json("/touch/electrodes", t_ns, index, {"grasp": grasp, "sensors": {
                    sensor: values[k * ELECTRODES:(k + 1) * ELECTRODES].tolist() for k, sensor in enumerate(SENSORS)}})
                rec.json("/touch/label", t_ns, index, {"grasp": grasp, "object": object,
                                                       "orientation": grasps.orientation, "stable": bool(stable),
                                                       "row": index + 1})
        counts[grasps.orientation] = len(grasps.objects)
    return {**{f"{orientation} grasps": count for orientation, count in counts.items()}, "skipped": len(skipped)}
