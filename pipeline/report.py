"""`report.md` of a run, rebuilt from its manifest and tables with the flow's template.

Templates live in `dashboards/reports/<flow>.md`; a placeholder `{{name}}` is replaced by a
section made from the run's files (`{{table:NAME}}` renders `tables/NAME.parquet`), so a report can
always be regenerated from what the run recorded (`dexter report DIR`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pandas as pd

from pipeline.home import PROJECT_ROOT
from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.digests import file_digest
from stages.common.parquet_io import read_table

TEMPLATES = PROJECT_ROOT / "dashboards" / "reports"
PAPER_TABLE = PROJECT_ROOT / "datasets" / "reference" / "push_paper_table1.csv"
PLACEHOLDER = re.compile(r"\{\{([a-z_]+)(?::([a-z_]+))?\}\}")


def write_report(run_dir: Path) -> Path:
    """Render `report.md` for the run in `run_dir` (atomically) and return its path."""
    run_dir = Path(run_dir)
    manifest_path = run_dir / "manifest.json"
    if not manifest_path.is_file():
        raise InputError("not a run folder (no manifest.json)", source=run_dir, field="manifest.json")
    try:
        manifest = json.loads(manifest_path.read_text())
    except json.JSONDecodeError as error:
        raise InputError(f"not valid JSON ({error})", source=manifest_path) from None
    from pipeline.flows import FLOWS

    check_manifest(manifest, manifest_path)
    check_tables(run_dir, manifest)
    spec = FLOWS.get(manifest["flow"])
    template_path = TEMPLATES / f"{(spec.template if spec and spec.template else manifest['flow'])}.md"
    template = template_path.read_text() if template_path.is_file() else "# {{flow}}\n\n{{stages}}\n\n{{config}}\n"
    text = PLACEHOLDER.sub(lambda m: _section(m.group(1), m.group(2), run_dir, manifest), template)
    path = run_dir / "report.md"
    with AtomicFile(path) as out:
        out.file.write(text.encode())
    return path


# What a report reads of a manifest: the run's keys, and of each stage its own (`pipeline.run`).
MANIFEST_FIELDS = {"flow": str, "config": dict, "stages": dict, "code_version": str, "runner": str}
STAGE_FIELDS = {"cache_hit": bool, "compute_seconds": (int, float), "summary": dict}


def check_manifest(manifest, path: Path) -> None:
    """Refuse a manifest without the fields a report reads, naming the first one missing or wrong."""
    if not isinstance(manifest, dict):
        raise InputError(f"expected a JSON object, got {type(manifest).__name__}", source=path)
    for field, kind in MANIFEST_FIELDS.items():
        if not isinstance(manifest.get(field), kind):
            raise InputError(f"missing or not a {_kind_name(kind)}", source=path, field=field)
    for name, stage in manifest["stages"].items():
        if not isinstance(stage, dict):
            raise InputError("not a JSON object", source=path, field=f"stages.{name}")


def _stage_field(stage: dict, name: str, field: str):
    value = stage.get(field)
    kind = STAGE_FIELDS[field]
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise InputError(f"missing or not a {_kind_name(kind)}", source="manifest.json", field=f"stages.{name}.{field}")
    return value


def _kind_name(kind) -> str:
    names = {str: "string", dict: "JSON object", bool: "boolean", int: "number", float: "number"}
    return " or ".join(dict.fromkeys(names[k] for k in (kind if isinstance(kind, tuple) else (kind,))))


def check_tables(run_dir: Path, manifest: dict) -> None:
    """Refuse to report from a table that is not what its stage wrote: the manifest keeps each
    output's SHA-256, and a table edited or damaged with its schema intact would otherwise be
    reported as the run's result (and a deleted one left out of the report without a word).

    Raises:
        InputError: naming the first table that is missing or whose content differs from its digest.
    """
    for name, stage in manifest["stages"].items():
        digests = stage.get("digests", {})
        if not isinstance(digests, dict):
            raise InputError("not a JSON object", source=run_dir / "manifest.json", field=f"stages.{name}.digests")
        for relative, digest in digests.items():
            path = run_dir / relative
            if not relative.startswith("tables/"):
                continue
            if not path.is_file():
                raise InputError("missing: its stage wrote it (manifest.json lists it); run the flow again into "
                                 "this folder with --resume to restore it", source=path)
            if file_digest(path) != digest:
                raise InputError("differs from what its stage wrote (its SHA-256 in manifest.json): edited or "
                                 "damaged; run the flow again into this folder with --resume --verify-cache to restore it",
                                 source=path, field="sha256")


def _section(name: str, argument: str | None, run_dir: Path, manifest: dict) -> str:
    if name == "flow":
        return manifest["flow"]
    if name == "table":
        path = run_dir / "tables" / f"{argument}.parquet"
        return markdown_table(read_table(path, argument)) if path.is_file() else f"*(no {argument} table)*"
    if name == "figures":
        figures = sorted((run_dir / "figures").glob("*.png"))
        return "\n\n".join(f"![{f.stem}](figures/{f.name})" for f in figures) or "*(no figures)*"
    if name == "paper":
        path = run_dir / "tables" / "push_summary.parquet"
        return paper_comparison(read_table(path, "push_summary")) if path.is_file() else "*(no push_summary table)*"
    if name in ("grasp_paper", "grasp_directions"):
        path = run_dir / "tables" / "grasp_summary.parquet"
        if not path.is_file():
            return "*(no grasp_summary table)*"
        from pipeline import grasp_report

        summary = read_table(path, "grasp_summary")
        if name == "grasp_paper":
            return grasp_report.paper_comparison(summary, argument or "")
        results = run_dir / "tables" / "grasp_results.parquet"
        if not results.is_file():
            return "*(no grasp_results table)*"
        return grasp_report.directions(summary, read_table(results, "grasp_results"))
    if name == "icra_table_iii":
        path = run_dir / "tables" / "icra_thresholds.parquet"
        if not path.is_file():
            return "*(no icra_thresholds table)*"
        from pipeline import grasp_report

        return grasp_report.icra_table_iii(read_table(path, "icra_thresholds"))
    if name == "hmm_selection":
        return hmm_selection_text(manifest["config"])
    if name == "behaviour":
        path = run_dir / "tables" / "trials.parquet"
        return behaviour_counts(read_table(path, "trials")) if path.is_file() else "*(no trials table)*"
    if name == "stages":
        return _stages(manifest)
    if name == "rerun":
        files = sorted((run_dir / "rerun").glob("*.rrd"))
        lines = [f"- `rerun/{f.name}`" for f in files]
        return "Rerun recordings (open with `rerun FILE`, or `dexter view DIR`):\n\n" + "\n".join(lines)
    if name == "config":
        return "```json\n" + json.dumps(manifest["config"], indent=2) + "\n```"
    raise InputError(f"unknown placeholder '{name}'", source=TEMPLATES / f"{manifest['flow']}.md", field=name)


def hmm_selection_text(config: dict) -> str:
    """How the run's HMM pairs got their states and mixtures, from its config."""
    if config.get("hmm_states"):
        return f"Each HMM pair has the states and mixtures the config fixes: {config['hmm_states']} × {config['hmm_mix']}."
    per_class = config.get("hmm_select_per_class")
    if config.get("hmm_selection") == "all":
        return (f"Each HMM pair's states (2–6) and mixtures (2–5) are chosen once for the data set, by the lowest "
                f"equal error rate on at most {per_class} of its grasps of each class (`hmm_selection=all`, the "
                "papers' protocol): the choice has seen grasps later tested, so its rates lean optimistic.")
    return (f"Each HMM pair's states (2–6) and mixtures (2–5) are chosen inside each training fold, by the lowest "
            f"equal error rate on at most {per_class} of the fold's training grasps of each class "
            "(`hmm_selection=nested`): no test grasp helps choose. `grasp_results` holds each fold's choice.")


def markdown_table(frame: pd.DataFrame, digits: int = 4) -> str:
    """A pipe table with floats rounded to `digits` significant places."""
    def cell(value) -> str:
        if isinstance(value, float):
            return "—" if math.isnan(value) else f"{value:.{digits}g}"
        return str(value)

    header = "| " + " | ".join(frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows])


def behaviour_counts(trials: pd.DataFrame) -> str:
    """How many pushes slid, turned, tipped or toppled: the variety a forward model must learn."""
    counts = {
        "trials": len(trials),
        "moved (> 5 mm)": int(trials["moved"].sum()),
        "slid flat (moved, tilt ≤ 10°)": int((trials["moved"] & (trials["max_tilt"] <= 10.0)).sum()),
        "rotated > 30°": int((trials["max_rotation"] > 30.0).sum()),
        "tipped (tilt > 10°)": int((trials["max_tilt"] > 10.0).sum()),
        "toppled (up axis > 60°)": int(trials["toppled"].sum()),
    }
    return markdown_table(pd.DataFrame({"behaviour": list(counts), "count": list(counts.values())}))


def _stages(manifest: dict) -> str:
    # Compute time of the stage itself (for a cache hit, of the run that computed it); stages
    # run side by side on a runner's workers, so the times add up to more than the wall time.
    rows = [{"stage": name, "cache hit": "yes" if _stage_field(s, name, "cache_hit") else "no",
             "compute s": float(_stage_field(s, name, "compute_seconds")),
             "summary": ", ".join(f"{k}={v}" for k, v in _stage_field(s, name, "summary").items())}
            for name, s in manifest["stages"].items()]
    timings = manifest.get("timings", {})
    head = (f"Code version `{manifest['code_version']}`, runner `{manifest['runner']}`; "
            f"{timings.get('stages_run', 0)} stages run, {timings.get('cache_hits', 0)} cache hits, "
            f"{timings.get('wall_seconds', 0)} s wall time.\n\n")
    return head + (markdown_table(pd.DataFrame(rows)) if rows else "*(no stages)*")


def paper_comparison(summary: pd.DataFrame) -> str:
    """Our largest training pool beside the paper's Table I, predictor by predictor (the paper's
    sizes are its pools: 9, 90 or 900 trials, of which cross-validation learns from all but a fold)."""
    paper = pd.read_csv(PAPER_TABLE)
    largest = summary[summary["pool_trials"] == summary["pool_trials"].max()]
    if largest.empty:
        return "*(no results)*"
    if not set(largest["experiment"]) & set(paper["experiment"]):
        return f"*(experiment {', '.join(sorted(set(largest['experiment'])))} is not in the paper's Table I)*"
    rows = []
    for ours in largest.itertuples():
        theirs = paper[(paper["experiment"] == ours.experiment) & (paper["predictor"] == ours.predictor)]
        found = len(theirs) > 0
        row = {"predictor": ours.predictor, "pool_trials ours": ours.pool_trials, "train_trials ours": ours.train_trials,
               "pool_trials paper": float(theirs["train_trials"].iloc[0]) if found else float("nan")}
        for column in ("E_av", "E_av_norm", "E_f", "E_f_norm"):
            row[f"{column} ours"] = getattr(ours, column)
            if column.endswith("_norm"):
                row[f"{column} ours ±95 %"] = getattr(ours, f"{column}_ci95")
            row[f"{column} paper"] = float(theirs[column].iloc[0]) if found else float("nan")
        rows.append(row)
    return (markdown_table(pd.DataFrame(rows)) + "\n\nPaper: Table I of the push paper, as printed (—: not reported). "
            "±95 %: half width of our interval, over fold means (one split: over test pushes).")
