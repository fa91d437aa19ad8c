"""Report sections of the grasp experiments: our rates beside the papers' tables, in the papers'
layout, and whether each direction the papers found holds in ours.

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

PAPER_TABLES = PROJECT_ROOT / "datasets" / "reference" / "grasp_paper_tables.csv"
KEYS = ("experiment", "trained_on", "classifier", "features", "samples")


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


def directions(summary: pd.DataFrame) -> str:
    """Each of the papers' directions that this run can test, and whether ours keeps it."""
    lines = []
    means = summary[summary["node"] == "mean"]

    def rate(frame: pd.DataFrame, **where) -> float | None:
        match = frame[np.logical_and.reduce([frame[k] == v for k, v in where.items()])] if where else frame
        return float(match["rate"].iloc[0]) if len(match) else None

    for classifier, features in sorted(set(zip(summary["classifier"], summary["features"]))):
        pair = f"{classifier} {features}"
        known = rate(means, experiment="known", classifier=classifier, features=features)
        unknown = rate(means, experiment="unknown", classifier=classifier, features=features)
        if known is not None and unknown is not None:
            lines.append(_verdict(f"known > unknown ({pair})", known - unknown, known, unknown))
        levels = [rate(summary, experiment="hierarchy", node=node, classifier=classifier, features=features)
                  for node in ("root", "level2_mean", "level3_mean")]
        if None not in levels:
            lines.append(_verdict(f"more information in the hierarchy is not worse ({pair}: level 1 ≤ 2 ≤ 3)",
                                  min(levels[1] - levels[0], levels[2] - levels[1]), *levels))
        curve = means[(means["experiment"] == "samples") & (means["classifier"] == classifier)
                      & (means["features"] == features)].sort_values("samples")
        if len(curve) > 1:
            lines.append(_verdict(f"more samples not worse ({pair}: {curve['samples'].iloc[0]} → "
                                  f"{curve['samples'].iloc[-1]} grasps)", curve["rate"].iloc[-1] - curve["rate"].iloc[0],
                                  curve["rate"].iloc[0], curve["rate"].iloc[-1]))
        tests = summary[(summary["experiment"] == "primitive") & (summary["classifier"] == classifier)
                        & (summary["features"] == features) & (summary["node"] != "mean")]
        own = tests[tests["trained_on"] == "own"].set_index("node")["rate"]
        transfers = tests[(tests["trained_on"] != "own") & tests["node"].isin(own.index)]
        if len(transfers):
            better = int(np.sum(own[transfers["node"]].to_numpy() > transfers["rate"].to_numpy()))
            lines.append(_verdict(f"a natural object's own data beat a primitive's ({pair}: in {better} of "
                                  f"{len(transfers)} transfers; mean own vs transferred)", better / len(transfers) - 0.5,
                                  float(own[transfers["node"]].mean()), float(transfers["rate"].mean())))
    klr = summary[(summary["classifier"] == "klr") & (summary["trained_on"] == "own")
                  & (summary["experiment"] == "known")]
    for node in sorted(set(klr["node"])):
        here = klr[klr["node"] == node].set_index("features")["rate"]
        if {"tactile+pose", "tactile", "pose"} <= set(here.index):
            lines.append(_verdict(f"pose + tactile ≥ each alone (klr, {node})",
                                  here["tactile+pose"] - max(here["tactile"], here["pose"]),
                                  here["tactile+pose"], here["tactile"], here["pose"]))
    return "\n".join(lines) or "*(no comparison of the papers applies to this run)*"


def _verdict(claim: str, margin: float, *rates: float) -> str:
    """`margin` > 0: the direction holds; 0: even (a 'not worse' holds, a 'better' does not)."""
    verdict = "holds" if margin > 1e-12 else "even" if margin > -1e-12 else "reversed"
    return f"- {claim}: **{verdict}** ({' vs '.join(f'{100 * r:.1f} %' for r in rates)})"
