"""The grasp-sim flow end to end on one object and strategy, and re-extraction with --from."""

import pandas as pd

from pipeline import config as configlib
from pipeline.cli import main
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


def test_an_object_the_hand_cannot_hold_stops_early_in_one_line(tmp_path, capfd):
    out = tmp_path / "heavy"
    argv = ["run", "grasp-sim", "--out", str(out), "--quiet", "--set", "objects=[cylinder]", "--set", "strategies=[side]",
            "--set", "per_class=2", "--set", "shards=1", "--set", "max_attempts=40", "--set", "give_up_attempts=3",
            "--set", "world.object_mass_scale=1000.0"]
    assert main(argv) == 2
    captured = capfd.readouterr()
    lines = [line for line in (captured.out + captured.err).splitlines() if line.strip()]
    assert len(lines) == 1 and "cylinder" in lines[0] and "no stable grasp in 3 attempts" in lines[0], lines
    assert "Traceback" in (out / "logs" / "prefect.log").read_text()  # the whole story is kept
