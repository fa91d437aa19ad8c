"""Stage `self-extend-summary` of `push-self-extend`: the learner's rows and the baselines in one
table per push and one per object, and the figure of transfer against learning from scratch on
each new object's held-out pushes (and of its modules on the other new objects' pushes)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from schemas.tables import table_schema  # noqa: E402
from stages.common.figures import save_figure  # noqa: E402
from stages.common.parquet_io import read_table, write_table  # noqa: E402
from stages.push.self_extend import load_calibration  # noqa: E402

CURVE_COLORS = {"transfer": (0.1, 0.6, 0.2), "scratch": (0.9, 0.5, 0.1), "oracle": (0.2, 0.4, 1.0)}
OTHER_COLORS = {"transfer": (0.45, 0.45, 0.45), "oracle": (0.7, 0.7, 0.7)}  # on another new object's pushes


def summarise(out_dir: Path, inputs: dict) -> dict:
    """Stage `self-extend-summary`: the learner's rows joined with the baselines into
    `tables/self_extend_results.parquet` and `tables/self_extend_summary.parquet` (with each
    object's misses and false creations, from the new objects' held-out scores gathered in
    `tables/self_extend_separation.parquet` and the calibration's spread); the new
    objects' transfer curves into `tables/self_extend_transfer.parquet` and
    `figures/self_extend_transfer.png` (error on held-out pushes against pushes learned from)."""
    learner = read_table(inputs["learner"][0], "self_extend_learner")
    base = pd.concat([read_table(p, "self_extend_baselines") for p in inputs["baselines"]], ignore_index=True)
    results = learner.merge(base, on="trial", how="left", validate="one_to_one").sort_values("order")
    write_table(results, out_dir / "tables" / "self_extend_results.parquet", "self_extend_results")
    parts = [read_table(p, "self_extend_separation") for p in inputs.get("separation", [])]
    separation = (pd.concat(parts, ignore_index=True) if parts
                  else pd.DataFrame({name: [] for name in table_schema("self_extend_separation").names}))
    write_table(separation, out_dir / "tables" / "self_extend_separation.parquet", "self_extend_separation")
    spread, _ = load_calibration(inputs["calibration"][0]).spread
    summary = results_summary(results, separation, spread)
    write_table(summary, out_dir / "tables" / "self_extend_summary.parquet", "self_extend_summary")
    curves = [read_table(p, "self_extend_transfer") for p in inputs.get("transfer", [])]
    curve = (pd.concat(curves, ignore_index=True) if curves
             else pd.DataFrame({name: [] for name in table_schema("self_extend_transfer").names}))
    write_table(curve, out_dir / "tables" / "self_extend_transfer.parquet", "self_extend_transfer")
    plot_transfer(curve, out_dir / "figures" / "self_extend_transfer.png")
    return {"misses": int(summary["miss"].sum()), "false creations": int(summary["false_creations"].sum()),
            **{f"{r.object}": f"modules created {r.modules_created}, E mixture {r.E_av_norm_mixture:.3f} oracle "
                              f"{r.E_av_norm_oracle:.3f}" for r in summary.itertuples()}}


def results_summary(results: pd.DataFrame, separation: pd.DataFrame, spread: float) -> pd.DataFrame:
    """Per object: pushes (and how many missed it), visits, modules created, identification, mean
    errors, and whether its creations were right (`creation_outcome`)."""
    rows = []
    for object, group in results.groupby("object", sort=False):
        known = bool(group["known"].iloc[0])
        identified_as = group["identified"]
        rows.append({"object": object, "known": known, "pushes": len(group),
                     "pushes_missed": int((group["contact_windows"] == 0).sum()), "visits": group["visit"].nunique(),
                     "modules_created": int(group["created"].sum()),
                     "identified_correctly": float((identified_as == object).mean()) if known else np.nan,
                     "steps_to_identify_median": float(group["steps_to_identify"].median())
                     if group["steps_to_identify"].notna().any() else np.nan,
                     "E_av_norm_mixture": float(group["E_av_norm_mixture"].mean()),
                     "E_av_norm_oracle": float(group["E_av_norm_oracle"].mean()),
                     "E_av_norm_scratch": float(group["E_av_norm_scratch"].mean()),
                     "E_av_norm_transfer": float(group["E_av_norm_transfer"].mean()),
                     "closest_known": group["closest_known"].iloc[0],
                     "E_av_norm_closest_known": float(group["E_av_norm_closest_known"].mean()),
                     **creation_outcome(separation[separation["object"] == object], known,
                                        int(group["created"].sum()), spread)})
    return pd.DataFrame(rows)


def creation_outcome(scores: pd.DataFrame, known: bool, created: int, spread: float) -> dict:
    """Whether an object's creations were right. A new object is separable when its own (oracle)
    module's mean novelty score on its held-out pushes exceeds every library module's by more
    than `spread`, the spread of one push's score of a known object under its own module: then a
    module should be created for it, and none is a miss. A module created for a known object, or
    for a new object that is not separable, is a false creation, as is any beyond the first."""
    means = scores.groupby("module")["score"].mean() if len(scores) else pd.Series(dtype=float)
    oracle = float(means.get("oracle", np.nan))
    library = means.drop("oracle", errors="ignore")
    best = str(library.idxmax()) if library.notna().any() else ""
    best_score = float(library[best]) if best else np.nan
    separable = bool(not known and oracle - best_score > spread)  # NaN compares False: not shown separable
    return {"oracle_score": oracle, "best_known": best, "best_known_score": best_score, "known_spread": spread,
            "separable": separable, "miss": separable and created == 0,
            "false_creations": max(created - 1, 0) if separable else created}


def plot_transfer(curve: pd.DataFrame, path: Path) -> None:
    """Mean E_av^norm on the held-out pushes (± one standard error) against the pushes learned
    from, transfer vs scratch (and the oracle for reference), one panel per new object; in grey,
    its transfer module and oracle on another new object's held-out pushes."""
    objects = list(dict.fromkeys(curve["object"])) or [None]
    figure, axes = plt.subplots(1, len(objects), figsize=(5.2 * len(objects), 4.0), dpi=120, squeeze=False)
    for axis, object in zip(axes[0], objects):
        own = curve[curve["object"] == object]
        for judged in dict.fromkeys(own["judged"]):
            for name in ("transfer", "scratch", "oracle"):
                rows = own[(own["judged"] == judged) & (own["model"] == name)].sort_values("pushes_seen")
                if rows.empty:
                    continue
                other = judged != object
                axis.errorbar(rows["pushes_seen"], rows["E_av_norm_mean"], yerr=rows["E_av_norm_sem"], marker="o",
                              capsize=3, label=f"{name}, on {judged}" if other else name,
                              color=OTHER_COLORS[name] if other else CURVE_COLORS[name],
                              linestyle="--" if name == "oracle" else ":" if other else "-")
        held_out = own.loc[own["judged"] == object, "held_out"]
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        axis.set_xlabel("pushes of the object learned from")
        axis.set_ylabel("$E_{av}^{norm}$, mean over held-out pushes")
        axis.set_title(f"new object: {object} ({int(held_out.iloc[0])} held-out pushes)" if len(held_out)
                       else "no new objects in the sequence")
        axis.grid(alpha=0.3)
        if axis.has_data():
            axis.legend()
    save_figure(figure, path)
