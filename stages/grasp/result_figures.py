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
from stages.grasp.splits import EXPERIMENTS

HEADLINE_NODES = ("mean", "all", "root", "level2_mean", "level3_mean")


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
    """The headline rates (means over nodes, pooled and root nodes) of each experiment, per
    classifier and feature set."""
    import matplotlib.pyplot as plt

    shown = summary[summary["node"].isin(HEADLINE_NODES) & (summary["experiment"] != "samples")]
    if shown.empty:  # only the learning curve ran: its largest size
        samples = summary[summary["experiment"] == "samples"]
        shown = samples[(samples["node"] == "mean") & (samples["samples"] == samples["samples"].max())]
    pairs = _series(shown)
    groups = list(shown[["experiment", "node", "trained_on"]].drop_duplicates().itertuples(index=False, name=None))
    groups.sort(key=lambda g: (EXPERIMENTS.index(g[0]), g[1], g[2]))
    figure, axes = plt.subplots(figsize=(max(6.0, 1.2 * len(pairs) + 0.25 * len(groups) * len(pairs) + 2.0), 4.2))
    width = 0.8 / max(1, len(groups))
    for k, (experiment, node, trained_on) in enumerate(groups):
        rows = shown[(shown["experiment"] == experiment) & (shown["node"] == node)
                     & (shown["trained_on"] == trained_on)].set_index(["classifier", "features"])
        rates = [rows["rate"].get(pair, np.nan) for pair in pairs]
        label = experiment if node == "mean" and trained_on in ("own", "others") else f"{experiment}: {node}" + (
            f" ← {trained_on}" if trained_on not in ("own", "others", "all") else "")
        axes.bar(np.arange(len(pairs)) + (k - (len(groups) - 1) / 2) * width, rates, width, label=label)
    axes.set_xticks(np.arange(len(pairs)), [f"{c}\n{f}" for c, f in pairs], fontsize=8)
    axes.set_ylim(0.0, 1.0)
    axes.axhline(0.5, color="grey", linewidth=0.8, linestyle=":")
    axes.set_ylabel("correct classification rate")
    axes.set_title(title)
    axes.legend(fontsize=7, ncol=max(1, len(groups) // 8 + 1))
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
    """ROC curves of each experiment (every test grasp of its tests pooled), one curve per
    classifier and feature set, with the area under it; a stable grasp judged stable is a true positive."""
    import matplotlib.pyplot as plt

    experiments = [e for e in EXPERIMENTS if e in set(scores["experiment"])]
    figure, axes = plt.subplots(1, len(experiments), figsize=(3.8 * len(experiments), 3.8), squeeze=False)
    for ax, experiment in zip(axes[0], experiments):
        here = scores[scores["experiment"] == experiment]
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
    the SVM if it ran (the paper's choice), else the first."""
    import matplotlib.pyplot as plt

    experiment = "hierarchy" if "hierarchy" in set(scores["experiment"]) else \
        [e for e in EXPERIMENTS if e in set(scores["experiment"])][0]
    here = scores[(scores["experiment"] == experiment) & (scores["trained_on"] == "own")]
    if here.empty:
        here = scores[scores["experiment"] == experiment]
    classifier = "svm" if "svm" in set(here["classifier"]) else here["classifier"].iloc[0]
    here = here[here["classifier"] == classifier]
    features = here["features"].iloc[0]
    here = here[(here["features"] == features) & (here["samples"] == here["samples"].max())]
    nodes = sorted(set(here["node"]), key=lambda n: (n != "root", n))[:max_nodes]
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
