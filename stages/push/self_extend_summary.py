"""Stage `self-extend-summary` of `push-self-extend`: the learner's rows and the baselines in one
table per push and one per object, and the figure of transfer against learning from scratch."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from stages.common.figures import save_figure  # noqa: E402
from stages.common.parquet_io import read_table, write_table  # noqa: E402

CURVE_COLORS = {"transfer": (0.1, 0.6, 0.2), "scratch": (0.9, 0.5, 0.1), "oracle": (0.2, 0.4, 1.0)}


def summarise(out_dir: Path, inputs: dict) -> dict:
    """Stage `self-extend-summary`: the learner's rows joined with the baselines into
    `tables/self_extend_results.parquet`, `tables/self_extend_summary.parquet` and
    `figures/self_extend_transfer.png` (error against pushes seen of each new object)."""
    learner = read_table(inputs["learner"][0], "self_extend_learner")
    base = pd.concat([read_table(p, "self_extend_baselines") for p in inputs["baselines"]], ignore_index=True)
    results = learner.merge(base, on="trial", how="left", validate="one_to_one").sort_values("order")
    write_table(results, out_dir / "tables" / "self_extend_results.parquet", "self_extend_results")
    summary = results_summary(results)
    write_table(summary, out_dir / "tables" / "self_extend_summary.parquet", "self_extend_summary")
    plot_transfer(results[~results["known"]], out_dir / "figures" / "self_extend_transfer.png")
    return {f"{r.object}": f"modules created {r.modules_created}, E mixture {r.E_av_norm_mixture:.3f} oracle "
                           f"{r.E_av_norm_oracle:.3f}" for r in summary.itertuples()}


def results_summary(results: pd.DataFrame) -> pd.DataFrame:
    """Per object: pushes, visits, modules created, identification and mean errors."""
    rows = []
    for object, group in results.groupby("object", sort=False):
        known = bool(group["known"].iloc[0])
        identified_as = group["identified"]
        rows.append({"object": object, "known": known, "pushes": len(group), "visits": group["visit"].nunique(),
                     "modules_created": int(group["created"].sum()),
                     "identified_correctly": float((identified_as == object).mean()) if known else np.nan,
                     "steps_to_identify_median": float(group["steps_to_identify"].median())
                     if group["steps_to_identify"].notna().any() else np.nan,
                     "E_av_norm_mixture": float(group["E_av_norm_mixture"].mean()),
                     "E_av_norm_oracle": float(group["E_av_norm_oracle"].mean()),
                     "E_av_norm_scratch": float(group["E_av_norm_scratch"].mean()),
                     "E_av_norm_transfer": float(group["E_av_norm_transfer"].mean())})
    return pd.DataFrame(rows)


def plot_transfer(results: pd.DataFrame, path: Path) -> None:
    """E_av^norm against the pushes of the new object seen before, transfer vs scratch (and the
    oracle for reference), one panel per new object."""
    objects = list(dict.fromkeys(results["object"]))
    figure, axes = plt.subplots(1, max(len(objects), 1), figsize=(5.2 * max(len(objects), 1), 4.0), dpi=120,
                                squeeze=False)
    for axis, object in zip(axes[0], objects):
        rows = results[results["object"] == object].sort_values("pushes_seen")
        for name in ("transfer", "scratch", "oracle"):
            axis.plot(rows["pushes_seen"], rows[f"E_av_norm_{name}"], marker="o", label=name,
                      color=CURVE_COLORS[name], linestyle="--" if name == "oracle" else "-")
        axis.set_xlabel("pushes of the object seen before")
        axis.set_ylabel("$E_{av}^{norm}$ of the next push")
        axis.set_title(f"new object: {object}")
        axis.grid(alpha=0.3)
        axis.legend()
    save_figure(figure, path)
