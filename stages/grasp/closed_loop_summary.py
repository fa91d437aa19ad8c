"""Stage `closed-loop-summary`: the grasp-closed-loop flow's tables, figure and Rerun recording.

Tables in the layout of the ICRA paper: per object and analytic label, how the executed grasps
ended (Table I: `planned_levels`); the spread of levels of a few grasps executed again and again
(Table II: `repeated_levels`); and per policy the trials' success, drop and give-up rates
(`closed_loop_summary`). The recording shows each object's boxes and hypotheses and, trial by
trial, what each policy did.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from schemas.tables import TABLES
from stages.common import se3
from stages.common.figures import save_figure
from stages.common.parquet_io import read_table, write_table
from stages.common.rerun_log import Recording
from stages.grasp.closed_loop import POLICIES
from stages.grasp.episode import resting_pose
from stages.grasp.objects import grasp_object, object_label
from stages.grasp.physical_test import LEVELS
from stages.grasp.planner import hand_frame, object_boxes, plan_hypotheses

APPROACH_START = 0.12
"""m: how far before the box's centre a hypothesis's gripper frame is drawn (plus its Δ)."""

COLOURS = {"success": (60, 180, 75), "dropped": (230, 25, 75), "gave_up": (255, 225, 25), "no_grasp": (128, 128, 128)}


def summarise_closed_loop(out_dir: Path, inputs: dict, *, planner: dict, seed: int,
                          stable_level: str = "rotated") -> dict:
    """`tables/planned_grasps`, `planned_levels`, `repeated_levels`, `closed_loop_results` and
    `closed_loop_summary`, `figures/closed_loop.png` and `rerun/closed_loop.rrd`.

    Args:
        inputs: `planned` (the held-out objects' planned_grasps parts), `repeated` (the repeated
            grasps' part, if any) and `results` (the closed_loop_results parts).
        planner: `preshape`, `offsets` and `max_boxes`, to draw the hypotheses again.
        stable_level: the physical test's lowest stable level (`ShakeParams.stable_level`).
    """
    planned, repeated, results = (_gathered(inputs.get(key, []), table) for key, table in (
        ("planned", "planned_grasps"), ("repeated", "planned_grasps"), ("results", "closed_loop_results")))
    summary = closed_loop_summary(results)
    write_table(planned, out_dir / "tables" / "planned_grasps.parquet", "planned_grasps")
    write_table(planned_levels(planned, stable_level), out_dir / "tables" / "planned_levels.parquet", "planned_levels")
    write_table(repeated_levels(repeated), out_dir / "tables" / "repeated_levels.parquet", "repeated_levels")
    write_table(results, out_dir / "tables" / "closed_loop_results.parquet", "closed_loop_results")
    write_table(summary, out_dir / "tables" / "closed_loop_summary.parquet", "closed_loop_summary")
    figure = out_dir / "figures" / "closed_loop.png"
    save_figure(outcomes_figure(results), figure)
    _record(out_dir / "rerun" / "closed_loop.rrd", planned, results, figure, planner, seed)
    overall = summary[summary["object"] == "all"].set_index("policy")
    return {f"{policy} success": float(overall.loc[policy, "success"]) for policy in overall.index}


def _gathered(parts: list[Path], table: str) -> pd.DataFrame:
    """The parts of one table as one frame (no parts: the table, empty)."""
    if not parts:
        return pd.DataFrame({name: pd.Series(dtype=object) for name in TABLES[table].names})
    return pd.concat([read_table(p, table) for p in parts], ignore_index=True)


def planned_levels(planned: pd.DataFrame, stable_level: str = "rotated") -> pd.DataFrame:
    """ICRA Table I: per object and analytic label (s / u), the planned grasps without and with
    the offsets Δ, the executions ending at each level, how many were stable and unstable, and
    how many were of hypotheses that held in the nominal world (their grasp without uncertainty
    reached `stable_level`)."""
    frame = planned.assign(label=np.where(planned["analytic_stable"], "s", "u"),
                           planned=planned["hypothesis"].map(lambda name: re.sub(r"@\d+mm", "", name)))
    held = LEVELS[LEVELS.index(stable_level):]
    rows = []
    for (object, label), group in frame.groupby(["object", "label"], sort=True):
        counts = group["level"].value_counts()
        rows.append({"object": object, "analytic": label, "planned": group["planned"].nunique(),
                     "with_offsets": group["hypothesis"].nunique(),
                     **{level: int(counts.get(level, 0)) for level in LEVELS},
                     "stable": int(group["stable"].sum()), "unstable": int((~group["stable"]).sum()),
                     "nominal_stable": int(group["analytic_level"].isin(held).sum())})
    return pd.DataFrame(rows, columns=["object", "analytic", "planned", "with_offsets", *LEVELS, "stable", "unstable",
                                       "nominal_stable"])


def repeated_levels(repeated: pd.DataFrame) -> pd.DataFrame:
    """ICRA Table II: per repeated grasp, its analytic label and its executions' levels."""
    rows = []
    for (object, name), group in repeated.groupby(["object", "hypothesis"], sort=False):
        counts = group["level"].value_counts()
        rows.append({"object": object, "hypothesis": name, "analytic": "S" if group["analytic_stable"].iloc[0] else "U",
                     "analytic_level": group["analytic_level"].iloc[0], "executions": len(group),
                     **{level: int(counts.get(level, 0)) for level in LEVELS}})
    return pd.DataFrame(rows, columns=["object", "hypothesis", "analytic", "analytic_level", "executions", *LEVELS])


def closed_loop_summary(results: pd.DataFrame) -> pd.DataFrame:
    """Per object and policy, and over all objects (`all`): the trials' rates and costs."""
    def rates(group: pd.DataFrame) -> dict:
        successes = int(group["success"].sum())
        return {"trials": len(group), "success": successes / len(group), "dropped": float(group["dropped"].mean()),
                "gave_up": float((group["outcome"] == "gave_up").mean()), "attempts": float(group["attempts"].mean()),
                "regrasps_per_success": float((group["attempts"] - 1).sum()) / successes if successes else float("nan"),
                "seconds_per_attempt": float(np.average(group["seconds_per_attempt"], weights=group["attempts"]))
                if group["attempts"].sum() else float("nan")}

    rows = []
    order = [p for p in POLICIES if p in set(results["policy"])]
    for object in [*sorted(set(results["object"])), "all"]:
        mine = results[(results["object"] == object) | (object == "all")]
        for policy in order:
            group = mine[mine["policy"] == policy]
            if len(group):  # a policy not tried on this object has no rates
                rows.append({"object": object, "policy": policy, **rates(group), **_paired_drops(mine, policy)})
    return pd.DataFrame(rows)


def _paired_drops(results: pd.DataFrame, policy: str) -> dict:
    """Against open loop on the same trials (same placements, same palm errors): the trials whose
    drop one policy avoided and the other did not, and the sign test's one-sided p-value that
    `policy` drops less. Policies meet the same trials, so pairing removes the trials' own spread."""
    paired = results[results["policy"] == policy].merge(results[results["policy"] == "open_loop"],
                                                          on=["object", "trial"], suffixes=("", "_open"))
    if policy == "open_loop" or paired.empty:
        return {"drops_avoided": 0, "drops_added": 0, "drop_p_value": float("nan")}
    avoided = int((paired["dropped_open"] & ~paired["dropped"]).sum())
    added = int((paired["dropped"] & ~paired["dropped_open"]).sum())
    p_value = binomtest(avoided, avoided + added, 0.5, alternative="greater").pvalue if avoided + added else 1.0
    return {"drops_avoided": avoided, "drops_added": added, "drop_p_value": float(p_value)}


def outcomes_figure(results: pd.DataFrame):
    """Stacked bars per policy: the share of trials that succeeded, dropped, gave up, found no grasp."""
    import matplotlib.pyplot as plt

    objects = sorted(set(results["object"]))
    policies = [p for p in POLICIES if p in set(results["policy"])]
    figure, axes = plt.subplots(1, len(objects), figsize=(4 * len(objects), 3.5), squeeze=False, sharey=True)
    for ax, object in zip(axes[0], objects):
        mine = results[results["object"] == object]
        bottom = np.zeros(len(policies))
        for outcome, colour in COLOURS.items():
            share = np.array([(mine.loc[mine["policy"] == p, "outcome"] == outcome).mean() for p in policies])
            ax.bar(policies, share, bottom=bottom, color=np.array(colour) / 255, label=outcome)
            bottom += share
        ax.set_title(object_label(object))
        ax.tick_params(axis="x", rotation=30)
    axes[0][0].set_ylabel("share of trials")
    axes[0][-1].legend(fontsize=7)
    figure.suptitle("Closed-loop grasping on held-out objects")
    figure.tight_layout()
    return figure


def _record(path: Path, planned: pd.DataFrame, results: pd.DataFrame, figure: Path, planner: dict, seed: int) -> None:
    """Per object: its mesh, its boxes, its hypotheses as gripper frames (x: the closing direction,
    z: the approach) with their approach lines (green: analytically stable), and on the `step` timeline, trial by trial, where each policy's last grasp was."""
    stable = planned.drop_duplicates("hypothesis").set_index(["object", "hypothesis"])["analytic_stable"]
    with Recording(path, "dexter", "grasp-closed-loop") as rec:
        rec.set_time(0, 0.0)
        rec.encoded_image("figures/closed_loop", figure.read_bytes(), media_type="image/png")
        for k, object in enumerate(sorted(set(results["object"]))):
            root = f"world/{object_label(object)}"
            model = grasp_object(object)
            T = resting_pose(model, "standing")
            T[0, 3] += 0.4 * k  # side by side
            vertices, faces = model.mesh()
            rec.wireframe(f"{root}/mesh", se3.transform_points(T, vertices), faces, color=(180, 180, 180))
            boxes = object_boxes(model, planner["max_boxes"], seed=seed)
            for i, box in enumerate(boxes):
                rec.pose(f"{root}/boxes/{i}", *se3.to_pos_quat(T @ box.pose()))
                rec.box(f"{root}/boxes/{i}", box.half_extents, (80, 120, 220, 90))
            hypotheses = {h.name: h for h in plan_hypotheses(boxes, T, planner["preshape"], tuple(planner["offsets"]))}
            for name, h in hypotheses.items():
                good = bool(stable.get((object, name), False))
                distance = APPROACH_START + h.offset
                entity = f"{root}/hypotheses/{_entity(h)}"
                rec.frame(entity, *se3.to_pos_quat(hand_frame(h, distance)), axis_length=0.03)
                rec.line_strip(f"{entity}/approach", [(0.0, 0.0, 0.0), (0.0, 0.0, distance)],
                               color=(60, 180, 75) if good else (230, 25, 75), static=True)
            mine = results[results["object"] == object]
            for _, row in mine.iterrows():
                last = row["tried"].split()[-1] if row["tried"] else None
                rec.set_time(int(row["trial"]), float(row["trial"]))
                if last in hypotheses:
                    rec.points(f"{root}/outcomes/{row['policy']}", [hand_frame(hypotheses[last], 0.1)[:3, 3]],
                               color=COLOURS[row["outcome"]], radii=0.01)
                rec.text(f"{root}/log", f"trial {row['trial']} {row['policy']}: {row['outcome']} after "
                                        f"{row['attempts']} attempt(s)")
            rec.set_time(0, 0.0)


def _entity(h) -> str:
    """A hypothesis's place in the recording's tree: box and face, then Δ, then the hand's roll."""
    return f"b{h.box}{h.face}/{1000 * h.offset:.0f}mm/roll{math.degrees(h.plan.roll):.0f}"
