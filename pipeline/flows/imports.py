"""Flows that import real recordings into Dexter's own MCAP recordings and Parquet tables."""

from __future__ import annotations

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.configs import ImportMitPushConfig
from pipeline.run import RunContext
from stages.push.extract import extract_push
from stages.push.import_mit import import_mit_push
from stages.push.mit_push import scan_mit_push


def import_mit_push_flow(ctx: RunContext, config: ImportMitPushConfig) -> None:
    """import-mit-push (one recording per data set folder) → extract → report."""
    files = scan_mit_push(config.folder(), config.skip_bad)
    pushes = ctx.digest_files(files.pushes)
    recordings = ctx.run("import-mit-push", import_mit_push,
                         {"datasets": [path.parent.name for path in pushes], "skipped": sorted(files.skipped),
                          "tip_radius": config.tip_radius},
                         {"pushes": pushes, "meshes": ctx.digest_files(files.meshes)})
    ctx.run("extract", extract_push, {"blueprint": FLOW_BLUEPRINTS["push-sim"], "camera_trials": 0},
            {"episodes": sorted(path for path in recordings.values() if path.suffix == ".mcap")})
