"""Stages `predict-variant` and `ablation`: which parts of the product of experts earn their place.

The variants build up the product (the global expert alone, with the contact expert, with the
shape experts) and then switch off, one at a time, each thing ours adds to the paper's KDE
experts: the prior pseudo-count, the density floor and the shape experts' judging only tilt,
lift and sink. The nearest-neighbour truncation cannot be switched off at the training sizes
(every kernel at every optimiser generation); its variant widens it 4 times instead. One
variant adds what the ablation showed does not help, the shape samples' heading copies; another
lets the local expert judge only where the contact point goes, not how the object turns. Each variant predicts the same test pushes as the full model, so
`tables/push_ablation.parquet` compares them push by push: a paired difference to `full` with its
95 % interval and a Wilcoxon signed-rank p-value.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from stages.common.figures import save_figure
from stages.common.intervals import half_width, paired_difference
from stages.common.parquet_io import read_table, write_table
from stages.push.evaluate import predict_push

FULL = "full"
# variant: (predictor of `stages.push.evaluate.PREDICTORS`, its constructor settings)
VARIANTS: dict[str, tuple[str, dict]] = {
    "global": ("single_expert", {}),
    "global+contact": ("multi_expert", {"experts": ("global", "local")}),
    FULL: ("multi_expert", {}),
    "no_prior": ("multi_expert", {"prior_distance": np.inf}),
    "wide_prior": ("multi_expert", {"prior_width": 10.0}),
    "no_floor": ("multi_expert", {"floor_distance": np.inf}),
    "neighbours_128": ("multi_expert", {"n_neighbours": 128}),
    "heading_copies": ("multi_expert", {"shape_headings": 8}),
    "shape_judges_all": ("multi_expert", {"shape_judges": "all"}),
    "local_translation": ("multi_expert", {"local_judges": "translation"}),
}
MEASURES = ["E_av_norm", "E_f_norm", "finger_penetration", "ground_penetration"]


def predict_variant(out_dir: Path, inputs: dict, *, variant: str, experiment: str, **design) -> dict:
    """Stage `predict-variant[EXPERIMENT/VARIANT]`: `predict_push` with the variant's predictor and
    settings; its parts are tagged `EXPERIMENT-VARIANT-`."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant '{variant}' (known: {', '.join(VARIANTS)})")
    predictor, settings = VARIANTS[variant]
    return predict_push(out_dir, inputs, experiment=experiment, predictor=predictor, settings={predictor: settings},
                        tag=f"{experiment}-{variant}-", **design)


def summarise_ablation(out_dir: Path, inputs: dict, *, variants: list[str]) -> dict:
    """Stage `ablation`: `tables/push_ablation.parquet` and `figures/ablation.png`.

    Args:
        inputs: `errors`, the `prediction_errors` parts of the variants, in the order of `variants`.
    """
    if len(inputs["errors"]) != len(variants):
        raise ValueError(f"{len(inputs['errors'])} error parts for {len(variants)} variants")
    errors = pd.concat([read_table(path, "prediction_errors").assign(variant=variant)
                        for path, variant in zip(inputs["errors"], variants)], ignore_index=True)
    table = ablation_table(errors)
    write_table(table, out_dir / "tables" / "push_ablation.parquet", "push_ablation")
    plot_ablation(table, out_dir / "figures" / "ablation.png")
    return {f"E_av_norm[{r.experiment}/{r.variant}]": round(float(r.E_av_norm), 4) for r in table.itertuples()}


def ablation_table(errors: pd.DataFrame) -> pd.DataFrame:
    """Per experiment and variant: mean errors and penetrations over the test pushes, the
    interval of E_av_norm's mean, and E_av_norm's paired difference to the full model."""
    rows = []
    for experiment, runs in errors.groupby("experiment", sort=False):
        full = runs[runs["variant"] == FULL].set_index("trial")
        for variant, run in runs.groupby("variant", sort=False):
            run = run.set_index("trial")
            row = {"experiment": experiment, "variant": variant, "predictor": run["predictor"].iloc[0],
                   "pool_trials": int(run["pool_trials"].iloc[0]), "train_trials": int(run["train_trials"].iloc[0]),
                   **{m: float(run[m].mean()) for m in MEASURES},
                   "E_av_norm_ci95": half_width(run["E_av_norm"]), "n_test": len(run)}
            if len(full) and set(run.index) == set(full.index):
                paired = paired_difference(run["E_av_norm"], full.loc[run.index, "E_av_norm"])
                row |= {"vs_full": paired["difference"], "vs_full_low": paired["low"],
                        "vs_full_high": paired["high"], "vs_full_p": paired["p_value"]}
            else:
                row |= {"vs_full": np.nan, "vs_full_low": np.nan, "vs_full_high": np.nan, "vs_full_p": np.nan}
            rows.append(row)
    return pd.DataFrame(rows)


def plot_ablation(table: pd.DataFrame, path: Path) -> None:
    """Per experiment (a column of panels): E_av^norm per variant with its 95 % interval, and the
    finger's and the ground's penetration, which the error alone does not show."""
    experiments = list(table["experiment"].unique())
    figure, axes = plt.subplots(2, len(experiments), figsize=(5 * len(experiments), 6.4), squeeze=False)
    for column, experiment in enumerate(experiments):
        rows = table[table["experiment"] == experiment]
        at = np.arange(len(rows))
        error, depth = axes[0, column], axes[1, column]
        colors = ["tab:green" if v == FULL else "tab:gray" for v in rows["variant"]]
        error.barh(at, rows["E_av_norm"], xerr=rows["E_av_norm_ci95"], color=colors, capsize=3)
        error.axvline(1.0, color="k", lw=0.8, ls=":")
        error.set_xlabel("E_av^norm (1: standing still)")
        error.set_title(f"{experiment}: ablation")
        depth.barh(at - 0.2, rows["finger_penetration"], height=0.4, color="tab:red", label="finger in object")
        depth.barh(at + 0.2, rows["ground_penetration"], height=0.4, color="tab:brown", label="object in table")
        depth.set_xlabel("penetration, mean per push (mm·steps)")
        depth.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False)
        for axis in (error, depth):
            axis.set_yticks(at, rows["variant"])
            axis.invert_yaxis()
            axis.grid(axis="x", alpha=0.3)
    save_figure(figure, path)
