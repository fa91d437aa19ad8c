"""Flows that import real recordings into Dexter's own MCAP recordings and Parquet tables."""

from __future__ import annotations

from pathlib import Path

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.configs import ImportBts3Config, ImportMitPushConfig
from pipeline.run import RunContext
from stages.grasp.bts3 import scan_bts3
from stages.grasp.extract_touch import extract_touch
from stages.grasp.import_bts3 import import_bts3
from stages.push.extract import extract_push
from stages.push.import_mit import import_mit_push
from stages.push.mit_push import scan_mit_push


def import_mit_push_flow(ctx: RunContext, config: ImportMitPushConfig) -> None:
    """import-mit-push (one recording per data set folder) → extract → report."""
    mit_push_tables(ctx, config)


def mit_push_tables(ctx: RunContext, config: ImportMitPushConfig) -> dict[str, Path]:
    """import-mit-push → extract; returns the extraction's outputs (the tables)."""
    files = scan_mit_push(config.folder(), config.skip_bad)
    pushes = ctx.digest_files(files.pushes)
    recordings = ctx.run("import-mit-push", import_mit_push,
                         {"datasets": [path.parent.name for path in pushes], "skipped": sorted(files.skipped),
                          "tip_radius": config.tip_radius},
                         {"pushes": pushes, "meshes": ctx.digest_files(files.meshes)})
    return ctx.run("extract", extract_push, {"blueprint": FLOW_BLUEPRINTS["push-sim"], "camera_trials": 0},
                   {"episodes": sorted(path for path in recordings.values() if path.suffix == ".mcap")})


def import_bts3_flow(ctx: RunContext, config: ImportBts3Config) -> None:
    """import-bts3 (one touch recording per file) → extract-touch → report."""
    touch_tables(ctx, config)


def touch_tables(ctx: RunContext, config: ImportBts3Config) -> dict[str, Path]:
    """import-bts3 → extract-touch; returns the extraction's outputs (the tables)."""
    files, skipped = scan_bts3(config.folder(), config.skip_bad, config.partial)
    recordings = ctx.run("import-bts3", import_bts3, {"skipped": sorted(skipped)}, {"files": ctx.digest_files(files)})
    return ctx.run("extract-touch", extract_touch, {},
                   {"episodes": sorted(p for p in recordings.values() if p.suffix == ".mcap")})
