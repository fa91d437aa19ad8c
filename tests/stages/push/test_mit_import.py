"""Importing the MIT pushing data set: a few real pushes through MCAP and Parquet, and bad files named."""

import shutil

import h5py
import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.configs import SHARED_DATASETS, ImportMitPushConfig
from schemas.errors import InputError
from stages.common.mcap_io import RecordingReader
from stages.push.extract import extract_push
from stages.push.import_mit import import_mit_push
from stages.push.mit_push import read_mit_push, scan_mit_push
from stages.push.object_registry import register_object
from stages.push.trials import load_trials

MIT = SHARED_DATASETS / "mit-push-abs"
pytestmark = pytest.mark.skipif(not MIT.is_dir(), reason=f"the shared MIT push data set is not at {MIT}")
FILES = {"train": ["motion_surface=abs_shape=rect1_a=0_v=75_i=2.000_s=0.800_t=0.349.h5",
                   "motion_surface=abs_shape=ellip3_a=0_v=75_i=0.000_s=0.800_t=0.349.h5"],
         "test_butter": ["motion_surface=abs_shape=butter_a=0_v=100_i=0.000_s=0.525_t=0.000.h5"]}


@pytest.fixture
def small_set(tmp_path):
    """Three pushes of three shapes in two data set folders, with the shapes' meshes."""
    root = tmp_path / "mit"
    for dataset, names in FILES.items():
        (root / dataset).mkdir(parents=True)
        for name in names:
            shutil.copy(MIT / dataset / name, root / dataset / name)
    (root / "obj").mkdir()
    for shape in ("rect1", "ellip3", "butter"):
        for suffix in (".obj", "_ext.npy"):
            shutil.copy(MIT / "obj" / f"{shape}{suffix}", root / "obj" / f"{shape}{suffix}")
    return root


def imported(root, out):
    files = scan_mit_push(root)
    import_mit_push(out, {"pushes": files.pushes, "meshes": files.meshes},
                    datasets=[p.parent.name for p in files.pushes], skipped=[])
    extract_push(out, {"episodes": sorted((out / "episodes").glob("*.mcap"))}, camera_trials=0)
    return pd.read_parquet(out / "tables" / "push_steps.parquet"), pd.read_parquet(out / "tables" / "trials.parquet")


def test_pushes_keep_their_samples_units_and_time_stamps_through_mcap_and_parquet(small_set, tmp_path):
    steps, trials = imported(small_set, tmp_path / "out")
    assert sorted((tmp_path / "out" / "episodes").iterdir()) == [
        tmp_path / "out" / "episodes" / "mit-push-test_butter.mcap", tmp_path / "out" / "episodes" / "mit-push-train.mcap"]
    assert list(trials["object"]) == ["mit_butter", "mit_ellip3", "mit_rect1"]  # by data set, then file name
    assert list(trials["dataset"]) == ["test_butter", "train", "train"]
    ellip3 = read_mit_push(small_set / "train" / FILES["train"][1])
    mine = steps[steps["trial"] == 1].sort_values("step")
    assert len(mine) == len(ellip3.object_pose) == trials.loc[1, "n_steps"]
    assert np.allclose(mine["time"], ellip3.object_pose[:, 0] - ellip3.object_pose[0, 0], atol=1e-9)
    assert np.allclose(mine[["object_x", "object_y"]], ellip3.object_pose[:, 1:3], atol=1e-12)  # metres
    yaw = 2 * np.arctan2(mine["object_qz"], mine["object_qw"])
    assert np.allclose(np.angle(np.exp(1j * (yaw - ellip3.object_pose[:, 3]))), 0.0, atol=1e-9)  # radians
    assert np.allclose(mine[["object_qx", "object_qy"]], 0.0) and np.allclose(mine["object_z"], 0.00635)
    assert np.allclose(mine["finger_x"], np.interp(ellip3.object_pose[:, 0], ellip3.tip_pose[:, 0],
                                                   ellip3.tip_pose[:, 1]))
    assert np.array_equal(mine[["object_x", "object_y"]], mine[["true_object_x", "true_object_y"]])
    assert mine["contact"].mean() > 0.9  # the tip pushes all along


def test_the_shapes_are_registered_in_the_motion_capture_frame(small_set, tmp_path):
    steps, trials = imported(small_set, tmp_path / "out")
    pushes = load_trials(steps, trials)
    half = {push.model.name: push.model.half_extents() for push in pushes}
    assert np.allclose(half["mit_rect1"], [0.045, 0.045, 0.00635], atol=1e-6)
    # The data set's ellipse and butter meshes lie along x; the capture has them along y.
    assert half["mit_ellip3"][1] > half["mit_ellip3"][0] and half["mit_butter"][1] > half["mit_butter"][0]
    reader = RecordingReader(tmp_path / "out" / "episodes" / "mit-push-train.mcap")
    assert reader.metadata()["object/mit_ellip3"]["turned_deg"] in {"90", "270"}
    assert "objects/mit_rect1.obj" in reader.attachments()


def test_a_truncated_file_is_named_and_skipped_only_when_asked(small_set, tmp_path, capsys):
    bad = small_set / "train" / FILES["train"][0]
    bad.write_bytes(bad.read_bytes()[:3000])
    with pytest.raises(InputError, match=rf"{bad.name}.*not a readable HDF5 file.*skip_bad=true"):
        scan_mit_push(small_set)
    out = tmp_path / "run"
    assert main(["run", "import-mit-push", "--set", f"path={small_set}", "--out", str(out), "--quiet"]) == 2
    assert bad.name in capsys.readouterr().err and not out.exists()
    files = scan_mit_push(small_set, skip_bad=True)
    assert list(files.skipped) == [f"train/{bad.name}"] and len(files.pushes) == 2


def test_missing_data_sets_and_foreign_names_are_errors_naming_them(small_set, tmp_path):
    broken = small_set / "train" / FILES["train"][1]
    with h5py.File(broken, "a") as file:
        del file["tip_pose"]
    with pytest.raises(InputError, match="field 'tip_pose': no data set 'tip_pose'"):
        read_mit_push(broken)
    stray = tmp_path / "pushes.h5"
    stray.write_bytes(b"")
    with pytest.raises(InputError, match="field 'file name'"):
        read_mit_push(stray)
    (small_set / "obj" / "butter.obj").unlink()
    with pytest.raises(InputError, match="butter.obj: field 'shape': no mesh"):
        scan_mit_push(small_set, skip_bad=True)


@pytest.mark.parametrize("column, change, words", [(1, 0.36, "moves 0.36 m between rows"),
                                                   (3, 1.0, "rad between rows")])
def test_a_damaged_pose_sample_is_refused_not_imported_as_a_motion(small_set, column, change, words):
    damaged = small_set / "train" / FILES["train"][0]
    assert read_mit_push(damaged)  # as recorded, it reads
    with h5py.File(damaged, "a") as file:
        rows = file["object_pose"][()]
        rows[len(rows) // 2, column] += change
        file["object_pose"][...] = rows
    with pytest.raises(InputError, match=words) as error:
        read_mit_push(damaged)
    assert error.value.field == "object_pose"


def test_without_the_shared_folder_the_flow_says_where_to_point_it(monkeypatch, tmp_path):
    monkeypatch.setattr("pipeline.configs.SHARED_DATASETS", tmp_path / "nowhere")
    with pytest.raises(InputError, match="--set path=DIR"):
        ImportMitPushConfig().validate()


def test_a_registered_name_keeps_its_mesh():
    mesh = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n"
    register_object("test_tetra", mesh, 0.1, "test")
    register_object("test_tetra", mesh, 0.1, "test")  # the same again: nothing to do
    with pytest.raises(InputError, match="registered already"):
        register_object("test_tetra", mesh + b"f 1 2 4\n", 0.1, "test")
    with pytest.raises(InputError, match="not an object name"):
        register_object("../escape", mesh, 0.1, "test")


def test_the_import_flow_writes_recordings_tables_and_a_report(small_set, tmp_path):
    from pipeline import config as configlib
    from pipeline.engine import run_flow

    config = configlib.to_dict(configlib.resolve(ImportMitPushConfig, overrides=[f"path={small_set}"]))
    out = run_flow("import-mit-push", config, tmp_path / "run", show_progress=False)
    trials = pd.read_parquet(out / "tables" / "trials.parquet")
    assert len(trials) == 3 and trials["moved"].all()
    assert (out / "rerun" / "extract.rrd").is_file() and "| trials | 3 |" in (out / "report.md").read_text()


def test_push_real_runs_both_experiments_with_the_one_step_metric(small_set, tmp_path):
    from pipeline import config as configlib
    from pipeline.configs import PushRealConfig
    from pipeline.engine import run_flow

    config = configlib.to_dict(configlib.resolve(PushRealConfig, overrides=[
        f"path={small_set}", "train_shapes=[rect1,ellip3]", "predictors=[static,single_expert]", "folds=2",
        "n_points=30"]))
    out = run_flow("push-real", config, tmp_path / "run", show_progress=False)
    summary = pd.read_parquet(out / "tables" / "push_summary.parquet").set_index(["experiment", "predictor"])
    assert summary.loc[("real-cv", "static"), "n_test"] == 2 and summary.loc[("real-new-shape", "static"), "n_test"] == 1
    assert summary.loc[("real-cv", "static"), "E_av_norm"] == pytest.approx(1.0)  # no motion: the whole range off
    steps = pd.read_parquet(out / "tables" / "resampled" / "push_steps.parquet")
    assert np.allclose(np.diff(steps.loc[steps["trial"] == 0, "time"]), 1 / 15)  # the models' step rate
    nmse = pd.read_parquet(out / "tables" / "one_step_nmse.parquet").set_index(["experiment", "predictor"])
    assert nmse.loc[("real-cv", "static"), "nmse"] > 1.0  # predicting no change is worse than the mean change
    assert set(pd.read_parquet(out / "tables" / "real_published.parquet")["model"]) >= {"analytical model"}
