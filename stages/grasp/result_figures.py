"""Figures of the grasp experiments: rates, learning curves, ROC curves and log-likelihood-ratio
histograms (TRO paper Fig. 11), as PNG and together in one Rerun recording.

Each figure is drawn only when its experiment ran: learning curves need `samples`, the
histograms are those of the hierarchy's nodes when it ran (else of the first experiment's nodes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.metrics import auc, roc_curve

from stages.common.figures import save_figure
from stages.common.rerun_log import Recording
from stages.grasp.splits import EXPERIMENTS, hierarchy_level

def plot_results(summary: pd.DataFrame, scores: pd.DataFrame, out_dir: Path, title: str) -> list[Path]:
    """Every figure that applies, in `figures/`; all of them also in `rerun/grasp_results.rrd`."""
    import matplotlib.pyplot as plt

    drawn = {"grasp_rates": rates_figure(summary, title), "grasp_roc": roc_figure(scores)}
    if "samples" in set(summary["experiment"]):
        drawn["grasp_learning"] = learning_figure(summary)
    drawn["grasp_llr"] = llr_figure(scores)
    paths = []
    with Recording(out_dir / "rerun" / "grasp_results.rrd", "dexter", "grasp-results") as rec:
        rec.set_time(0, 0.0)
        for name, figure in drawn.items():
            path = out_dir / "figures" / f"{name}.png"
            save_figure(figure, path)
            rec.encoded_image(f"figures/{name}", path.read_bytes(), media_type="image/png")
            paths.append(path)
    plt.close("all")
    return paths


def _series(frame: pd.DataFrame) -> list[tuple[str, str]]:
    return list(frame[["classifier", "features"]].drop_duplicates().itertuples(index=False, name=None))


def rates_figure(summary: pd.DataFrame, title: str):
    """The rates the papers' tables quote, one panel per kind of experiment: known / unknown / all
    (means over objects, pooled), the hierarchy's nodes and level means, the primitives' mean over
    the natural objects they judge; bars per classifier and feature set."""
    import matplotlib.pyplot as plt

    panels = []
    objects = summary[summary["experiment"].isin(["known", "unknown", "all"]) & summary["node"].isin(["mean", "all"])]
    if len(objects):
        panels.append(("objects", objects, [e for e in EXPERIMENTS if e in set(objects["experiment"])],
                       lambda rows, x: rows[rows["experiment"] == x]))
    hierarchy = summary[summary["experiment"] == "hierarchy"]
    if len(hierarchy):
        order = sorted(set(hierarchy["node"]), key=lambda n: (n.startswith("level"), hierarchy_level(n), n))
        panels.append(("hierarchy", hierarchy, order, lambda rows, x: rows[rows["node"] == x]))
    primitive = summary[(summary["experiment"] == "primitive") & summary["node"].str.startswith("mean")].copy()
    if len(primitive):  # the natural objects' own rates: per strategy when the data mix them
        primitive["model"] = np.where(primitive["trained_on"] == "own", primitive["node"].str.replace("mean", "own"),
                                      primitive["trained_on"])
        order = sorted(set(primitive["model"]), key=lambda m: (not m.startswith("own"), m))
        panels.append(("primitive: mean over the natural objects, by training node", primitive, order,
                       lambda rows, x: rows[rows["model"] == x]))
    if not panels:  # only the learning curve ran: its largest size
        samples = summary[(summary["experiment"] == "samples") & (summary["node"] == "mean")]
        largest = samples[samples["samples"] == samples["samples"].max()]
        panels.append((f"samples: {largest['samples'].max()} grasps", largest, ["samples"],
                       lambda rows, x: rows))
    widths = [max(4.0, 0.5 * len(xs) * max(1, len(_series(rows))) ** 0.5 + 2.0) for _, rows, xs, _ in panels]
    figure, axes = plt.subplots(len(panels), 1, figsize=(max(widths), 3.6 * len(panels)), squeeze=False)
    for ax, (name, rows, xs, pick) in zip(axes[:, 0], panels):
        pairs = _series(rows)
        width = 0.8 / max(1, len(pairs))
        for k, (classifier, features) in enumerate(pairs):
            mine = rows[(rows["classifier"] == classifier) & (rows["features"] == features)]
            rates = [pick(mine, x)["rate"].mean() if len(pick(mine, x)) else np.nan for x in xs]
            ax.bar(np.arange(len(xs)) + (k - (len(pairs) - 1) / 2) * width, rates, width,
                   label=f"{classifier} {features}")
        ax.set_xticks(np.arange(len(xs)), xs, fontsize=8, rotation=30 if len(xs) > 6 else 0)
        ax.set_ylim(0.0, 1.0)
        ax.axhline(0.5, color="grey", linewidth=0.8, linestyle=":")
        ax.set_ylabel("correct classification rate")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7, ncol=min(3, len(pairs)))
    figure.suptitle(title)
    return figure


def learning_figure(summary: pd.DataFrame):
    """Rate against the number of grasps, one panel per node (TRO Tables I and VI), ± one
    standard deviation over the folds."""
    import matplotlib.pyplot as plt

    curves = summary[summary["experiment"] == "samples"]
    nodes = sorted(set(curves["node"]) - {"mean"}) + ["mean"]
    figure, axes = plt.subplots(1, len(nodes), figsize=(3.6 * len(nodes), 3.4), squeeze=False, sharey=True)
    for ax, node in zip(axes[0], nodes):
        for classifier, features in _series(curves):
            rows = curves[(curves["node"] == node) & (curves["classifier"] == classifier)
                          & (curves["features"] == features)].sort_values("samples")
            ax.errorbar(rows["samples"], rows["rate"], yerr=rows["rate_std"], marker="o", capsize=3,
                        label=f"{classifier} {features}")
        ax.set_title(node)
        ax.set_xlabel("grasps (stable and unstable)")
        ax.set_ylim(0.4, 1.0)
    axes[0][0].set_ylabel("correct classification rate")
    axes[0][-1].legend(fontsize=7)
    return figure


def roc_figure(scores: pd.DataFrame):
    """ROC curves of each experiment (every test grasp of its tests pooled; for `primitive`, of the
    transfer tests only; for `samples`, of the largest size), one curve per classifier and feature
    set, with the area under it; a stable grasp judged stable is a true positive."""
    import matplotlib.pyplot as plt

    experiments = [e for e in EXPERIMENTS if e in set(scores["experiment"])]
    figure, axes = plt.subplots(1, len(experiments), figsize=(3.8 * len(experiments), 3.8), squeeze=False)
    for ax, experiment in zip(axes[0], experiments):
        here = scores[scores["experiment"] == experiment]
        if experiment == "primitive":
            here = here[here["trained_on"] != "own"]
        if experiment == "samples":
            here = here[here["samples"] == here["samples"].max()]
        for classifier, features in _series(here):
            rows = here[(here["classifier"] == classifier) & (here["features"] == features)]
            if rows["stable"].nunique() < 2:
                continue
            false_positive, true_positive, _ = roc_curve(rows["stable"], rows["log_odds"])
            ax.plot(false_positive, true_positive,
                    label=f"{classifier} {features} ({auc(false_positive, true_positive):.2f})")
        ax.plot([0, 1], [0, 1], color="grey", linewidth=0.8, linestyle=":")
        ax.set_title(experiment)
        ax.set_xlabel("unstable judged stable")
        ax.set_ylabel("stable judged stable")
        ax.legend(fontsize=6, loc="lower right")
    return figure


def llr_figure(scores: pd.DataFrame, max_nodes: int = 8):
    """Histograms of log (1 − P(S)) / P(S) for stable (blue) and unstable (red) test grasps per node,
    as the TRO paper's Fig. 11: the less they overlap, the more separable the node. One classifier:
    the SVM on image moments alone if it ran (the paper's choice, Section V-D), else the first."""
    import matplotlib.pyplot as plt

    experiment = "hierarchy" if "hierarchy" in set(scores["experiment"]) else \
        [e for e in EXPERIMENTS if e in set(scores["experiment"])][0]
    here = scores[(scores["experiment"] == experiment) & (scores["trained_on"] == "own")]
    if here.empty:
        here = scores[scores["experiment"] == experiment]
    classifier = "svm" if "svm" in set(here["classifier"]) else sorted(set(here["classifier"]))[0]
    here = here[here["classifier"] == classifier]
    features = min(set(here["features"]), key=lambda f: (f != "tactile", f))  # image moments, else any
    here = here[here["features"] == features]
    if experiment == "samples":  # the largest training sets
        here = here[here["samples"] == here["samples"].max()]
    nodes = sorted(set(here["node"]), key=lambda n: (hierarchy_level(n) if experiment == "hierarchy" else 0, n))
    nodes = nodes[:max_nodes]
    figure, axes = plt.subplots(1, len(nodes), figsize=(3.2 * len(nodes), 3.0), squeeze=False)
    for ax, node in zip(axes[0], nodes):
        ratio = -here.loc[here["node"] == node, "log_odds"].to_numpy()
        stable = here.loc[here["node"] == node, "stable"].to_numpy()
        bins = np.linspace(np.percentile(ratio, 1), np.percentile(ratio, 99) + 1e-9, 25)
        ax.hist(np.clip(ratio[stable], bins[0], bins[-1]), bins, color="lightskyblue", alpha=0.7, label="stable")
        ax.hist(np.clip(ratio[~stable], bins[0], bins[-1]), bins, color="red", alpha=0.5, label="unstable")
        ax.axvline(0.0, color="black", linewidth=0.8)
        ax.set_title(node, fontsize=9)
        ax.set_xlabel("log (1 − P(S)) / P(S)")
    axes[0][0].set_ylabel("grasps")
    axes[0][0].legend(fontsize=7)
    figure.suptitle(f"{experiment}: {classifier} {features}", fontsize=9)
    return figure
