"""Report sections of the grasp experiments: our rates beside the papers' tables, in the papers'
layout, and whether each direction the papers found holds in ours (a paired test, at 5 %).

The papers' numbers are in `datasets/reference/grasp_paper_tables.csv`, as printed: one row per
number, with the node it names and our counterpart (`ours`, empty when we have none: the paper's
deformable cylinder and two of its bottles; for Tables I and VI, which only have those, the closest
of ours). The paper's "box side" and "sphere side" are the box's and the sphere's own level-3
strategies, ours `box/box` and `sphere/sphere`.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.home import PROJECT_ROOT
from stages.common.intervals import paired_difference
from stages.grasp.splits import hierarchy_level

PAPER_TABLES = PROJECT_ROOT / "datasets" / "reference" / "grasp_paper_tables.csv"
ICRA_TABLE_III = PROJECT_ROOT / "datasets" / "reference" / "icra_table_iii.csv"  # rates and (states; mixtures) as printed
KEYS = ("experiment", "trained_on", "classifier", "features", "samples")
SIGNIFICANCE = 0.05  # a direction holds only when the paired test rejects a tie at this level


def paper_tables() -> pd.DataFrame:
    return pd.read_csv(PAPER_TABLES, dtype={"ours": str}, keep_default_na=False,
                       converters={"rate": lambda v: float(v) if v else math.nan})


def paper_comparison(summary: pd.DataFrame, table: str) -> str:
    """The paper's `table` (e.g. `tro_ii`) with ours beside each number: a cell reads "ours (paper)"
    in percent; rows are the paper's nodes, then, for a table over several objects, ours that it
    has no counterpart for."""
    paper = paper_tables()
    paper = paper[paper["table"] == table]
    if paper.empty:
        return f"*(no paper table '{table}')*"
    varying = [key for key in KEYS if paper[key].nunique() > 1] or ["classifier"]
    columns = list(dict.fromkeys(paper[varying].itertuples(index=False, name=None)))
    ours = _ours(summary, paper)
    if ours.empty:
        return f"*(this run has none of the tests of {_title(table)})*"
    rows = []
    for node, mapped in dict.fromkeys(paper[["node", "ours"]].itertuples(index=False, name=None)):
        theirs = paper[paper["node"] == node]
        row = {"node": node if mapped in ("", node) else f"{node} (ours: {mapped})"}
        for column in columns:
            match = theirs[np.logical_and.reduce([theirs[k] == v for k, v in zip(varying, column)])]
            row[" ".join(map(str, column))] = _cell(_lookup(ours, mapped, varying, column),
                                                    match["rate"].iloc[0] if len(match) else None)
        rows.append(row)
    for node in sorted(set(ours["node"]) - set(paper["ours"])) if paper["node"].nunique() >= 3 else []:
        row = {"node": f"(ours only) {node}"}
        for column in columns:
            row[" ".join(map(str, column))] = _cell(_lookup(ours, node, varying, column), None)
        rows.append(row)
    from pipeline.report import markdown_table

    return (f"**{_title(table)}** (cells: ours % (paper %); —: not measured; *below chance*: the paper "
            f"left it out)\n\n" + markdown_table(pd.DataFrame(rows)))


def _title(table: str) -> str:
    paper, _, number = table.partition("_")
    return f"{paper.upper()} Table {number.upper()}" if number not in ("edge",) else "IROS box-edge experiment"


def _ours(summary: pd.DataFrame, paper: pd.DataFrame) -> pd.DataFrame:
    """Our summary rows with the paper table's experiment, classifiers and feature sets."""
    keep = summary["experiment"].isin(set(paper["experiment"])) & summary["classifier"].isin(
        set(paper["classifier"])) & summary["features"].isin(set(paper["features"]))
    return summary[keep]


def _lookup(ours: pd.DataFrame, node: str, varying: list[str], column: tuple) -> float | None:
    if not node:
        return None
    match = ours[(ours["node"] == node) & np.logical_and.reduce(
        [ours[k] == v for k, v in zip(varying, column) if k != "samples" or ours["experiment"].eq("samples").all()])]
    return float(match["rate"].iloc[0]) if len(match) else None


def _cell(ours: float | None, paper: float | None) -> str:
    left = "—" if ours is None else f"{100 * ours:.1f}"
    right = "—" if paper is None else "*below chance*" if math.isnan(paper) else f"{100 * paper:.1f}"
    return f"{left} ({right})"


def directions(summary: pd.DataFrame, results: pd.DataFrame) -> str:
    """Each of the papers' directions that this run can test, judged by a paired test: *holds* when
    ours is better at the 5 % level (Wilcoxon signed-rank over the units named), *reversed* when it
    is worse at that level, *within noise* otherwise."""
    lines = []
    per_node = summary[~summary["node"].isin(["mean", "all", "root"]) & ~summary["node"].str.endswith("_mean")]
    for classifier, features in sorted(set(zip(summary["classifier"], summary["features"]))):
        pair = f"{classifier} {features}"
        nodes = per_node[(per_node["classifier"] == classifier) & (per_node["features"] == features)]
        folds = results[(results["classifier"] == classifier) & (results["features"] == features)]
        known = nodes[nodes["experiment"] == "known"].set_index("node")["rate"]
        unknown = nodes[nodes["experiment"] == "unknown"].set_index("node")["rate"]
        both = known.index.intersection(unknown.index)
        if len(both):
            lines.append(_verdict(f"known > unknown ({pair}; over objects)", known[both], unknown[both]))
        hierarchy = folds[folds["experiment"] == "hierarchy"]
        if len(hierarchy):
            level = hierarchy.assign(level=[hierarchy_level(n) for n in hierarchy["node"]]).pivot_table(
                index="fold", columns="level", values="rate", aggfunc="mean").dropna()
            for lower, upper in ((1, 2), (2, 3)):
                if {lower, upper} <= set(level.columns):
                    lines.append(_verdict(f"more information in the hierarchy helps ({pair}: level {upper} > "
                                          f"{lower}; over folds)", level[upper], level[lower]))
        sized = folds[folds["experiment"] == "samples"]
        if sized["samples"].nunique() > 1:
            small, large = sized["samples"].min(), sized["samples"].max()
            paired = sized.pivot_table(index=["node", "fold"], columns="samples", values="rate").dropna()
            lines.append(_verdict(f"more samples help ({pair}: {large} > {small} grasps; over nodes and folds)",
                                  paired[large], paired[small]))
        tests = nodes[nodes["experiment"] == "primitive"]
        own = tests[tests["trained_on"] == "own"].set_index("node")["rate"]
        transfers = tests[(tests["trained_on"] != "own") & tests["node"].isin(own.index)]
        if len(transfers):
            lines.append(_verdict(f"a natural object's own data beat a primitive's ({pair}; over transfers)",
                                  own[transfers["node"]].to_numpy(), transfers["rate"].to_numpy()))
    klr = results[(results["classifier"] == "klr") & (results["trained_on"] == "own")
                  & (results["experiment"] == "known")]
    for node in sorted(set(klr["node"])):
        here = klr[klr["node"] == node].pivot_table(index="fold", columns="features", values="rate").dropna()
        for alone in ("tactile", "pose"):
            if {"tactile+pose", alone} <= set(here.columns):
                lines.append(_verdict(f"pose + tactile > {alone} alone (klr, {node}; over folds)",
                                      here["tactile+pose"], here[alone]))
    return "\n".join(lines) or "*(no comparison of the papers applies to this run)*"


def _verdict(claim: str, ours, other) -> str:
    """One claim's line: both means, the paired difference with its 95 % interval and p-value."""
    test = paired_difference(np.asarray(ours, dtype=float), np.asarray(other, dtype=float))
    significant = test["p_value"] < SIGNIFICANCE
    verdict = "holds" if significant and test["difference"] > 0 else \
        "reversed" if significant and test["difference"] < 0 else "within noise"
    return (f"- {claim}: **{verdict}** ({100 * np.mean(ours):.1f} % vs {100 * np.mean(other):.1f} %, difference "
            f"{100 * test['difference']:+.1f} [{100 * test['low']:+.1f}, {100 * test['high']:+.1f}] points, "
            f"p {test['p_value']:.3g}, n = {len(np.asarray(ours))})")


def icra_table_iii(ours: pd.DataFrame) -> str:
    """The ICRA paper's Table III with ours beside each cell: the rate at each threshold and the
    structure that gave it, with and without cross-validation. The paper gives each of the pair's
    two HMMs its own structure (stable, unstable); ours share one."""
    from pipeline.report import markdown_table

    paper = pd.read_csv(ICRA_TABLE_III).set_index(["protocol", "threshold"])
    chosen = ours[ours["chosen"]].set_index(["protocol", "threshold"])
    rows = []
    for threshold in sorted(set(chosen.index.get_level_values("threshold")) | set(paper.index.get_level_values(
            "threshold"))):
        row = {"threshold": threshold}
        for protocol, label in (("cross_validation", "cross-validated"), ("no_cross_validation", "75/25 split")):
            theirs = paper.loc[(protocol, threshold)] if (protocol, threshold) in paper.index else None
            mine = chosen.loc[(protocol, threshold)] if (protocol, threshold) in chosen.index else None
            row[f"{label}: rate"] = _cell(None if mine is None else float(mine["rate"]),
                                          None if theirs is None else float(theirs["rate"]))
            structure = "—" if theirs is None else "{}, {}; {}, {}".format(*(int(theirs[k]) for k in (
                "states_stable", "states_unstable", "mix_stable", "mix_unstable")))
            row[f"{label}: states; mixtures"] = (
                f"{'—' if mine is None else f'{int(mine.n_states)}; {int(mine.n_mix)}'} ({structure})")
        rows.append(row)
    return "**ICRA Table III** (cells: ours (paper))\n\n" + markdown_table(pd.DataFrame(rows))
