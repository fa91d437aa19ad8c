"""The grasp-sim flow end to end on one object and strategy, and re-extraction with --from."""

import pandas as pd

from pipeline import config as configlib
from pipeline.configs import GraspSimConfig
from pipeline.engine import run_flow


def grasp_config(*overrides):
    return configlib.to_dict(configlib.resolve(GraspSimConfig, overrides=list(overrides)))


def test_a_small_run_records_balanced_grasps_and_re_extracts_to_the_same_tables(tmp_path):
    # Over the default scales the first two attempts give one grasp of each class; at scale 1 alone it takes 39.
    config = grasp_config("objects=[cylinder]", "strategies=[side]", "per_class=1", "shards=1")
    out = run_flow("grasp-sim", config, tmp_path / "run", show_progress=False)
    grasps = pd.read_parquet(out / "tables" / "grasps.parquet")
    assert len(grasps) == 2 and grasps["stable"].sum() == 1
    assert (out / "episodes" / "grasps-cylinder-side-00.mcap").is_file()
    assert (out / "rerun" / "grasps.rrd").is_file()
    report = (out / "report.md").read_text()
    assert "| cylinder | side |" in report and "grasp_levels.png" in report
    again = run_flow("grasp-sim", config, tmp_path / "again", from_dir=out, show_progress=False)
    pd.testing.assert_frame_equal(pd.read_parquet(again / "tables" / "grasp_sequences.parquet"),
                                  pd.read_parquet(out / "tables" / "grasp_sequences.parquet"))
