"""Importing the BTS3 grasps: a few real grasps through MCAP and Parquet, and damaged files named."""

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.configs import SHARED_DATASETS, ImportBts3Config
from schemas.errors import InputError
from stages.grasp.bts3 import ELECTRODE_COLUMNS, read_bts3, scan_bts3
from stages.grasp.extract_touch import extract_touch
from stages.grasp.import_bts3 import import_bts3

BTS3 = SHARED_DATASETS / "bts3"
pytestmark = pytest.mark.skipif(not BTS3.is_dir(), reason=f"the shared BTS3 data set is not at {BTS3}")
ROWS = 25


@pytest.fixture
def small_set(tmp_path):
    """The first rows of both orientations' files."""
    folder = tmp_path / "bts3"
    folder.mkdir()
    for name in ("biotac-palmdown-grasps.csv", "biotac-palmside-grasps.csv"):
        lines = (BTS3 / name).read_text().splitlines(keepends=True)
        (folder / name).write_text("".join(lines[:ROWS + 1]))
    return folder


def test_grasps_keep_their_labels_and_electrodes_through_mcap_and_parquet(small_set, tmp_path):
    files, skipped = scan_bts3(small_set, partial=True)
    out = tmp_path / "out"
    import_bts3(out, {"files": files}, skipped=[])
    assert sorted(p.name for p in (out / "episodes").iterdir()) == ["touch-bts3-palmdown.mcap",
                                                                    "touch-bts3-palmside.mcap"]
    summary = extract_touch(out, {"episodes": sorted((out / "episodes").glob("*.mcap"))})
    table = pd.read_parquet(out / "tables" / "touch_grasps.parquet")
    assert summary["grasps"] == len(table) == 2 * ROWS
    source = pd.read_csv(small_set / "biotac-palmside-grasps.csv")
    side = table[table["orientation"] == "palm_side"].sort_values("row")
    assert list(side["row"]) == list(range(1, ROWS + 1)) and side["grasp"].iloc[0] == "bts3-palm_side-0001"
    assert list(side["object"]) == list(source["object"])
    assert np.array_equal(side["stable"].to_numpy(), source["slipped"].to_numpy() == 0)
    electrodes = [c.replace("_biotac", "") for c in ELECTRODE_COLUMNS]
    assert np.array_equal(side[electrodes].to_numpy(), source[ELECTRODE_COLUMNS].to_numpy(dtype=float))  # raw
    counts = pd.read_parquet(out / "tables" / "touch_counts.parquet").set_index("orientation")
    assert counts.loc["all", "grasps"] == 2 * ROWS
    assert counts.loc["palm_side", "stable"] + counts.loc["palm_side", "slipped"] == ROWS


def test_a_truncated_file_is_named_with_its_row_and_skipped_only_when_asked(small_set, tmp_path, capsys):
    damaged = small_set / "biotac-palmdown-grasps.csv"
    text = damaged.read_text()
    damaged.write_text(text[:len(text) - 200])  # cut inside the last row
    with pytest.raises(InputError, match=rf"{damaged.name}: field '\w+_biotac_\d+': row {ROWS} is not a number"):
        read_bts3(damaged)
    out = tmp_path / "run"
    assert main(["run", "import-bts3", "--set", f"path={small_set}", "--set", "partial=true", "--out", str(out),
                 "--quiet"]) == 2
    assert damaged.name in capsys.readouterr().err and not out.exists()
    files, skipped = scan_bts3(small_set, skip_bad=True, partial=True)
    assert [p.name for p in files] == ["biotac-palmside-grasps.csv"] and list(skipped) == [damaged.name]


def test_a_file_cut_at_a_row_boundary_is_refused_by_its_published_counts(small_set, tmp_path, capsys):
    full = BTS3 / "biotac-palmdown-grasps.csv"
    assert scan_bts3(BTS3)[0]  # the published files pass as they are
    with pytest.raises(InputError, match="holds 1[0-9] stable and 1?[0-9] slipped grasps, the published file "
                                         "667 / 609") as error:
        scan_bts3(small_set)
    assert error.value.field == "slipped" and "biotac-palm" in error.value.source
    assert main(["run", "import-bts3", "--set", f"path={small_set}", "--out", str(tmp_path / "run"), "--quiet"]) == 2
    assert "partial=true" in capsys.readouterr().err and full.is_file()


def test_a_folder_without_one_orientations_file_is_a_part_of_the_data_set(tmp_path):
    folder = tmp_path / "bts3"
    folder.mkdir()
    (folder / "biotac-palmside-grasps.csv").write_bytes((BTS3 / "biotac-palmside-grasps.csv").read_bytes())
    with pytest.raises(InputError, match="no file of the palm_down grasps") as error:
        scan_bts3(folder)
    assert error.value.field == "path"
    assert [p.name for p in scan_bts3(folder, partial=True)[0]] == ["biotac-palmside-grasps.csv"]


def test_a_missing_column_or_a_label_not_0_or_1_is_named(small_set):
    path = small_set / "biotac-palmside-grasps.csv"
    frame = pd.read_csv(path)
    frame.drop(columns="th_biotac_7").to_csv(path, index=False)
    with pytest.raises(InputError, match="field 'th_biotac_7': missing column"):
        read_bts3(path)
    frame.assign(slipped=frame["slipped"].replace({1: 2})).to_csv(path, index=False)
    with pytest.raises(InputError, match="field 'slipped': row \\d+ is 2, not 0 or 1"):
        read_bts3(path)


def test_without_the_shared_folder_the_flow_says_where_to_point_it(monkeypatch, tmp_path):
    monkeypatch.setattr("pipeline.configs.SHARED_DATASETS", tmp_path / "nowhere")
    with pytest.raises(InputError, match="--set path=DIR"):
        ImportBts3Config().validate()


def test_the_import_flow_writes_recordings_tables_and_a_report(small_set, tmp_path):
    from pipeline import config as configlib
    from pipeline.engine import run_flow

    config = configlib.to_dict(configlib.resolve(ImportBts3Config, overrides=[f"path={small_set}", "partial=true"]))
    out = run_flow("import-bts3", config, tmp_path / "run", show_progress=False)
    assert len(pd.read_parquet(out / "tables" / "touch_grasps.parquet")) == 2 * ROWS
    assert (out / "rerun" / "touch.rrd").is_file() and f"| all | {2 * ROWS} |" in (out / "report.md").read_text()


def test_grasp_real_runs_every_protocol_and_beats_chance_on_real_touch(small_set, tmp_path):
    from pipeline import config as configlib
    from pipeline.configs import GraspRealConfig
    from pipeline.engine import run_flow

    config = configlib.to_dict(configlib.resolve(GraspRealConfig, overrides=[
        f"path={small_set}", "partial=true", "folds=3", "classifiers=[svm,klr]", "orientations=[both]"]))
    out = run_flow("grasp-real", config, tmp_path / "run", show_progress=False)
    summary = pd.read_parquet(out / "tables" / "touch_summary.parquet")
    assert len(summary) == 2 * 2 * 2 and (summary["folds"] == 3).all()  # protocols x classifiers x features
    results = pd.read_parquet(out / "tables" / "touch_results.parquet")
    held_out = results[results["protocol"] == "objects"]
    assert (held_out["n_train"] + held_out["n_test"] == 2 * ROWS).all()
    known = summary[(summary["protocol"] == "stratified") & (summary["features"] == "electrodes")]
    assert (known["rate"] > 0.8).all()  # the touch of objects seen in training tells a slip
    published = pd.read_parquet(out / "tables" / "real_published.parquet")
    assert "random forest" in set(published["model"]) and "| stratified | both |" in (out / "report.md").read_text()


def test_objects_protocol_never_tests_on_an_object_it_trained_on(small_set, tmp_path):
    from stages.grasp.evaluate_touch import touch_splits

    files, _ = scan_bts3(small_set, partial=True)
    import_bts3(tmp_path, {"files": files}, skipped=[])
    extract_touch(tmp_path, {"episodes": sorted((tmp_path / "episodes").glob("*.mcap"))})
    grasps = pd.read_parquet(tmp_path / "tables" / "touch_grasps.parquet")
    objects = grasps["object"].to_numpy()
    tested = []
    for train, test in touch_splits(grasps, "objects", 3, seed=0):
        assert not set(objects[train]) & set(objects[test])
        tested += list(test)
    assert sorted(tested) == list(range(len(grasps)))  # each grasp tested once
    stratified = [test for _, test in touch_splits(grasps, "stratified", 3, seed=0)]
    assert sorted(np.concatenate(stratified)) == list(range(len(grasps)))
