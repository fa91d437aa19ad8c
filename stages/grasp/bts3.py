"""Files of the BioTac SP grasp stability set BTS3 (Zapata-Impata, Gil and Torres, 2018), as Dexter reads them.

A Shadow hand with three BioTac SP sensors (index `ff`, middle `mf`, thumb `th`) closed on one of 41
objects, palm down or palm to the side; one snapshot of each sensor's 24 electrodes after closing,
and whether the object then slipped. One CSV per orientation: columns `object`, `slipped` (1: it
slipped) and `ff_biotac_1` … `th_biotac_24`. A file that is not of that form is an `InputError`
naming the file, the column and, where it is one, the row; so is a file that holds other counts of
stable and slipped grasps than the published ones (`PUBLISHED`), unless a part of the data set is
wanted: a file cut at a row boundary is well-formed, and only its counts tell.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from schemas.errors import InputError

SENSORS = ("ff", "mf", "th")
ELECTRODES = 24
ELECTRODE_COLUMNS = [f"{sensor}_biotac_{k}" for sensor in SENSORS for k in range(1, ELECTRODES + 1)]
ORIENTATIONS = {"palmdown": "palm_down", "palmside": "palm_side"}
"""File name word → orientation."""
PUBLISHED = {"palm_down": (667, 609), "palm_side": (603, 670)}
"""Stable and slipped grasps of each orientation's file, as the data set's authors give them."""


@dataclass(frozen=True)
class Bts3File:
    """One orientation's grasps, checked."""

    path: Path
    orientation: str  # palm_down or palm_side
    objects: list[str]
    stable: np.ndarray  # (N,) bool: the object did not slip
    electrodes: np.ndarray  # (N, 72): ff 1–24, mf 1–24, th 1–24, raw values


def orientation_of(path: Path) -> str:
    """palm_down or palm_side, from a file name like `biotac-palmdown-grasps.csv`."""
    found = [value for word, value in ORIENTATIONS.items() if word in Path(path).name]
    if len(found) != 1:
        raise InputError(f"cannot tell the orientation from the name (expected one of: {', '.join(ORIENTATIONS)})",
                         source=path, field="file name")
    return found[0]


def read_bts3(path: str | Path) -> Bts3File:
    """One BTS3 CSV, checked: every column there, every value a finite number, labels 0 or 1.

    Raises:
        InputError: naming the file, the column and the first bad row (1: the first data row).
    """
    path = Path(path)
    orientation = orientation_of(path)
    try:
        frame = pd.read_csv(path)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        raise InputError(f"not a readable CSV file ({str(error).strip()})", source=path) from None
    missing = [column for column in ("object", "slipped", *ELECTRODE_COLUMNS) if column not in frame.columns]
    if missing:
        raise InputError(f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing[:3])}"
                         f"{' …' if len(missing) > 3 else ''}", source=path, field=missing[0])
    if frame.empty:
        raise InputError("no grasps", source=path, field="object")
    values = frame[["slipped", *ELECTRODE_COLUMNS]].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        row, column = np.argwhere(bad)[0]
        raise InputError(f"row {row + 1} is not a number (a truncated or damaged file?)", source=path,
                         field=["slipped", *ELECTRODE_COLUMNS][column])
    if not np.isin(values[:, 0], (0.0, 1.0)).all():
        row = int(np.flatnonzero(~np.isin(values[:, 0], (0.0, 1.0)))[0])
        raise InputError(f"row {row + 1} is {values[row, 0]:g}, not 0 or 1", source=path, field="slipped")
    objects = frame["object"]
    if objects.isna().any():
        raise InputError(f"row {int(np.flatnonzero(objects.isna())[0]) + 1} names no object", source=path,
                         field="object")
    return Bts3File(path, orientation, [str(name) for name in objects], values[:, 0] == 0.0, values[:, 1:])


def check_published(grasps: Bts3File) -> None:
    """Refuse a file whose counts of stable and slipped grasps are not the published ones."""
    counts = (int(grasps.stable.sum()), int((~grasps.stable).sum()))
    if counts != PUBLISHED[grasps.orientation]:
        raise InputError(f"holds {counts[0]} stable and {counts[1]} slipped grasps, the published file "
                         f"{PUBLISHED[grasps.orientation][0]} / {PUBLISHED[grasps.orientation][1]}: truncated or "
                         "changed? (a part of the data set imports with --set partial=true)",
                         source=grasps.path, field="slipped")


def scan_bts3(folder: str | Path, skip_bad: bool = False, partial: bool = False
              ) -> tuple[list[Path], dict[str, str]]:
    """The readable BTS3 CSV files of `folder` (`biotac-*-grasps.csv`), and those skipped (file → why).

    Args:
        partial: accept files with fewer (or other) grasps than the published ones.

    Raises:
        InputError: no folder or no file; an unreadable file, or unless `partial` one with other
            counts than the published, unless `skip_bad`; unless `partial` (or files were skipped),
            an orientation's file missing.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("data set folder not found", source=folder, field="path")
    files = sorted(folder.glob("biotac-*-grasps.csv"))
    if not files:
        raise InputError("no BTS3 files (biotac-*-grasps.csv)", source=folder, field="path")
    good, skipped, orientations = [], {}, set()
    for path in files:
        try:
            grasps = read_bts3(path)
            if not partial:
                check_published(grasps)
        except InputError as error:
            if not skip_bad:
                raise InputError(f"{error.reason}; skip such files with --set skip_bad=true", source=error.source,
                                 field=error.field) from None
            skipped[path.name] = error.reason
            continue
        good.append(path)
        orientations.add(grasps.orientation)
    if not good:
        raise InputError("every file was skipped as unreadable", source=folder, field="path")
    missing = sorted(set(PUBLISHED) - orientations)
    if missing and not partial and not skipped:
        raise InputError(f"no file of the {' or '.join(missing)} grasps, which the published data set has (a part "
                         "of the data set imports with --set partial=true)", source=folder, field="path")
    return good, skipped
