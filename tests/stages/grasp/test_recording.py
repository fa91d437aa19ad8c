"""Grasp recordings: balanced sampling, same seed → same bytes, and extraction to the tables."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from schemas.channels import GRASP_TOPICS
from schemas.errors import InputError
from stages.common.mcap_io import RecordingReader, RecordingWriter
from stages.grasp.extract import extract_grasps, read_grasp_recording
from stages.grasp.hand import PADS
from stages.grasp.moments import MOMENTS, image_moments
from stages.grasp.simulate import simulate_grasps

SETTINGS = dict(object="cylinder", strategy="side", scales=[0.75, 1.0, 1.25], shard=0, stable=1, unstable=1, max_attempts=40,
                world={}, tactile={}, shake={}, setup={})


def record(out: Path, seed: int = 0) -> Path:
    counts = simulate_grasps(out, {}, seed=seed, **SETTINGS)
    assert counts["stable"] == 1 and counts["unstable"] == 1 and counts["attempts"] >= 2
    return out / "episodes" / "grasps-cylinder-side-00.mcap"


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    return record(tmp_path_factory.mktemp("grasps"))


def test_a_balanced_recording_has_the_grasp_channels_and_one_result_per_grasp(recording):
    with RecordingReader(recording) as reader:
        assert set(reader.channels()) == GRASP_TOPICS
        counts = reader.message_counts()
        assert counts["/grasp/result"] == 2
        assert counts["/grasp/tactile"] == counts["/grasp/joints"] == counts["/grasp/hand_pose"] > 2
        assert {m["stable"] for _, _, m in reader.messages("/grasp/result")} == {True, False}


def test_the_same_seed_gives_the_same_bytes(recording, tmp_path):
    assert record(tmp_path).read_bytes() == recording.read_bytes()


def test_every_pad_image_has_its_shape_and_the_table_holds_its_moments(recording):
    sequences, grasps, extras = read_grasp_recording(recording)
    assert len(grasps) == 2 and grasps["stable"].sum() == 1
    assert (grasps.loc[grasps["stable"], "level"].isin(["rotated", "pushed"])).all()
    for grasp, extra in extras.items():
        rows = sequences[sequences["grasp"] == grasp]
        for pad in PADS:
            images = extra["pads"][pad.name]
            assert images.shape == (len(rows), pad.shape.rows, pad.shape.cols)
            table = rows[[f"{pad.name}_{m}" for m in MOMENTS]].to_numpy()
            np.testing.assert_array_equal(table, image_moments(images))
        assert rows[[f"{pad.name}_m00" for pad in PADS]].to_numpy()[-1].sum() > 0  # pressed at the end
        assert np.all(np.diff(rows["t"]) > 0) and rows["t"].iloc[0] == 0.0


def test_extraction_writes_the_tables_counts_figure_and_rerun(recording, tmp_path):
    counts = extract_grasps(tmp_path, {"episodes": [recording]}, rerun_grasps=1)
    assert counts["grasps"] == 2 and counts["shown in rerun"] == 2
    table = pd.read_parquet(tmp_path / "tables" / "grasp_counts.parquet")
    row = table.iloc[0]
    assert (row["object"], row["strategy"], row["grasps"], row["stable"], row["unstable"]) == ("cylinder", "side",
                                                                                              2, 1, 1)
    assert row[["none", "reached", "lifted", "transported", "rotated", "pushed"]].sum() == 2
    assert (tmp_path / "rerun" / "grasps.rrd").stat().st_size > 0
    assert (tmp_path / "figures" / "grasp_levels.png").is_file() and (tmp_path / "figures" / "pads.png").is_file()


def test_the_grasps_table_says_how_much_of_the_pads_a_press_reached_and_the_analytic_label(recording):
    _, grasps, extras = read_grasp_recording(recording)
    for _, grasp in grasps.iterrows():
        last = [stack[-1] for stack in extras[grasp["grasp"]]["pads"].values()]
        touched = [image for image in last if image.max() > 20]  # 4 σ of the default noise
        assert grasp["pressed_texels"] == np.mean([(image > 15).sum() for image in touched])
        assert grasp["pressed_texels"] >= 10  # a cylinder side grasp: a stripe on every pad touched
        assert 0.0 <= grasp["saturated_fraction"] <= 0.05
        analytic = grasp["epsilon_force"] > 0.1 and grasp["epsilon_torque"] > 0 and grasp["epsilon_cmc"] <= 0.03
        assert grasp["stable_analytic"] == analytic


def test_a_recording_with_only_tactile_frames_is_refused_naming_a_missing_channel(recording, tmp_path):
    broken = tmp_path / "grasps-broken.mcap"
    with RecordingReader(recording) as reader, RecordingWriter(broken) as rec:
        for _, sequence, m in reader.messages("/grasp/tactile"):
            rec.json("/grasp/tactile", 0, sequence, m)
    with pytest.raises(InputError, match="field ./grasp/hand_pose.: channel missing"):
        read_grasp_recording(broken)


def test_rerun_mcap_check_accepts_a_grasp_recording(recording):
    rerun = Path(sys.executable).parent / "rerun"
    result = subprocess.run([rerun, "mcap", "check", recording], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_shard_that_records_nothing_still_has_the_channels_and_extracts(recording, tmp_path):
    counts = simulate_grasps(tmp_path / "empty", {}, seed=0, **{**SETTINGS, "max_attempts": 0})
    assert counts == {"attempts": 0, "misses": 0, "stable": 0, "unstable": 0}
    empty = tmp_path / "empty" / "episodes" / "grasps-cylinder-side-00.mcap"
    sequences, grasps, _ = read_grasp_recording(empty)
    assert len(sequences) == len(grasps) == 0
    assert extract_grasps(tmp_path / "out", {"episodes": [empty, recording]})["grasps"] == 2
    only_empty = extract_grasps(tmp_path / "none", {"episodes": [empty]})
    assert only_empty["grasps"] == 0
    assert pd.read_parquet(tmp_path / "none" / "tables" / "grasp_counts.parquet")["grasps"].tolist() == [0]


def test_malformed_messages_are_one_line_errors_naming_the_topic(recording, tmp_path):
    broken = tmp_path / "grasps-broken.mcap"
    with RecordingReader(recording) as reader, RecordingWriter(broken) as rec:
        for name, values in reader.metadata().items():
            rec.metadata(name, values)
        for topic in sorted(GRASP_TOPICS):
            for log_time, sequence, message in reader.messages(topic):
                if topic == "/grasp/joints":
                    rec.json(topic, log_time, sequence, {**message, "names": list(reversed(message["names"]))})
                elif topic in ("/grasp/hand_pose", "/grasp/object_pose"):
                    rec.pose(topic, log_time, sequence, [message.pose.position.x, message.pose.position.y,
                                                        message.pose.position.z],
                             [message.pose.orientation.x, message.pose.orientation.y,
                              message.pose.orientation.z, message.pose.orientation.w])
                else:
                    rec.json(topic, log_time, sequence, message)
    with pytest.raises(InputError, match="field '/grasp/joints': malformed message: joints of grasp"):
        read_grasp_recording(broken)
