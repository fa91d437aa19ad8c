"""Bad input ends with exit status 2 and one line naming the bad thing, before any work starts."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from mcap.writer import Writer

from pipeline.cli import main
from schemas.channels import CHANNELS
from stages.common.mcap_io import RecordingWriter


def run_cli(capsys, *argv):
    status = main(list(argv))
    err = capsys.readouterr().err.strip()
    return status, err


@pytest.mark.parametrize("argv, named", [
    (["run", "nosuchflow"], "nosuchflow"),
    (["run", "demo", "--set", "trails=3"], "trails"),
    (["run", "demo", "--set", "trials=lots"], "trials"),
    (["run", "demo", "--set", "world.com_offset=0.1"], "world.com_offset"),
    (["run", "demo", "--from", "/nonexistent/run"], "/nonexistent/run"),
    (["run", "demo", "--runner", "spark"], "spark"),
    (["run", "demo", "--workers", "0"], "--workers"),
    (["run", "track"], "--from"),
    (["run", "track-exp", "--set", "filter.cue=sift"], "filter.cue"),
    (["run", "track-exp", "--set", "trackers=['kalman']"], "trackers"),
    (["run", "track-exp", "--set", "scenarios=[accuracy,fog]"], "scenarios"),
    (["run", "track-exp", "--set", "occlusion_from=9"], "occlusion_seconds"),
    (["run", "track-bootstrap", "--set", "scenarios=[accuracy,blur]"], "scenarios"),
    (["run", "track-bootstrap", "--set", "film_pushes=1"], "film_pushes"),
    (["run", "track-bootstrap", "--set", "rounds=0"], "rounds"),
    (["bench", "track-fps", "--against", "/nonexistent/before.json"], "--against"),
    (["run", "push-sim", "--set", "camera.occluder_from=5", "--set", "camera.occluder_until=2"], "camera.occluder_until"),
    (["run", "grasp-sim", "--set", "strategies=[pinch]"], "strategies"),
    (["run", "grasp-sim", "--set", "objects=[cylinder,/nonexistent/mug.obj]"], "/nonexistent/mug.obj"),
    (["run", "grasp-sim", "--set", "per_class=0"], "per_class"),
    (["serve", "demo", "--cron", "every day"], "every day"),
    (["report", "/nonexistent/run"], "/nonexistent/run"),
    (["bench", "push-poe", "--poe-test-pushes", "0"], "--poe-test-pushes"),
])
def test_bad_arguments_exit_2_naming_the_thing(capsys, argv, named):
    status, err = run_cli(capsys, *argv)
    assert status == 2
    assert len(err.splitlines()) == 1
    assert named in err


def test_recording_with_wrong_schema_is_refused(tmp_path, capsys):
    episodes = tmp_path / "run" / "episodes"
    episodes.mkdir(parents=True)
    with open(episodes / "batch-0000.mcap", "wb") as handle:
        # Every push channel, but the push plan (a JSON message by contract) carries poses instead.
        writer = Writer(handle)
        writer.start()
        for topic, spec in CHANNELS.items():
            name = "foxglove.PoseInFrame" if topic == "/push/plan" else spec.schema_name
            schema = writer.register_schema(name, spec.schema_encoding, b"{}")
            writer.register_channel(topic, spec.message_encoding, schema)
        writer.finish()
    before = (episodes / "batch-0000.mcap").read_bytes()
    status, err = run_cli(capsys, "run", "demo", "--from", str(tmp_path / "run"), "--out", str(tmp_path / "out"))
    assert status == 2
    assert "batch-0000.mcap" in err and "/push/plan" in err
    assert (episodes / "batch-0000.mcap").read_bytes() == before
    assert not (tmp_path / "out").exists()


def test_recording_missing_a_channel_is_refused(tmp_path, capsys):
    episodes = tmp_path / "run" / "episodes"
    episodes.mkdir(parents=True)
    with RecordingWriter(episodes / "batch-0000.mcap") as rec:
        rec.pose("/finger/pose", 0, 0, [0, 0, 0], [0, 0, 0, 1])
    status, err = run_cli(capsys, "run", "demo", "--from", str(tmp_path / "run"))
    assert status == 2
    assert "batch-0000.mcap" in err and "/object/pose" in err


def test_report_of_a_table_with_the_wrong_schema_names_file_and_field(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "tables").mkdir(parents=True)
    (run / "manifest.json").write_text('{"flow": "demo", "config": {}, "stages": {}, "code_version": "x", '
                                       '"runner": "local"}')
    pd.DataFrame({"experiment": ["demo"], "predictor": ["static"]}).to_parquet(run / "tables" / "push_results.parquet")
    (run / "tables" / "push_results.parquet").rename(run / "tables" / "push_summary.parquet")
    status, err = run_cli(capsys, "report", str(run))
    assert status == 2
    assert "push_summary.parquet" in err and "pool_trials" in err


def test_report_refuses_a_table_that_is_not_what_its_stage_wrote(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "tables").mkdir(parents=True)
    table = run / "tables" / "push_results.parquet"
    table.write_bytes(b"as the stage wrote it")
    digest = hashlib.sha256(table.read_bytes()).hexdigest()
    (run / "manifest.json").write_text(json.dumps({
        "flow": "demo", "config": {}, "code_version": "x", "runner": "local",
        "stages": {"evaluate": {"outputs": ["tables/push_results.parquet"],
                                "digests": {"tables/push_results.parquet": digest}, "summary": {}}}}))
    table.write_bytes(b"as someone edited it")
    status, err = run_cli(capsys, "report", str(run))
    assert status == 2 and len(err.splitlines()) == 1
    assert "push_results.parquet" in err and "sha256" in err and not (run / "report.md").exists()


def test_report_refuses_a_run_whose_table_was_deleted(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "tables").mkdir(parents=True)
    (run / "manifest.json").write_text(json.dumps({
        "flow": "demo", "config": {}, "code_version": "x", "runner": "local",
        "stages": {"evaluate": {"outputs": ["tables/push_results.parquet"],
                                "digests": {"tables/push_results.parquet": "0" * 64}, "summary": {}}}}))
    status, err = run_cli(capsys, "report", str(run))
    assert status == 2 and len(err.splitlines()) == 1
    assert "push_results.parquet" in err and "missing" in err and not (run / "report.md").exists()


GOOD_MANIFEST = {"flow": "demo", "config": {}, "code_version": "x", "runner": "local", "stages": {}}


@pytest.mark.parametrize("manifest, field", [
    ({}, "flow"), ([], None), ({**GOOD_MANIFEST, "config": []}, "config"),
    ({**GOOD_MANIFEST, "stages": {"extract": 3}}, "stages.extract"),
    ({**GOOD_MANIFEST, "stages": {"extract": {"summary": {}, "compute_seconds": 1.0}}}, "stages.extract.cache_hit"),
    ({**GOOD_MANIFEST, "stages": {"extract": {"digests": [], "summary": {}}}}, "stages.extract.digests"),
])
def test_report_of_a_manifest_without_what_it_reads_names_the_field(tmp_path, capsys, manifest, field):
    run = tmp_path / "run"
    run.mkdir()
    (run / "manifest.json").write_text(json.dumps(manifest))
    status, err = run_cli(capsys, "report", str(run))
    assert status == 2 and len(err.splitlines()) == 1 and "manifest.json" in err
    assert field is None or f"'{field}'" in err
    assert not (run / "report.md").exists()


def test_console_script_exit_status(tmp_path):
    dexter = Path(sys.executable).parent / "dexter"
    done = subprocess.run([str(dexter), "run", "demo", "--set", "seed=x"], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["dexter: error: config: field 'seed': expected int, got str 'x'"]


def test_an_unloadable_grasp_mesh_is_one_line_naming_the_file(tmp_path, capsys):
    mesh = tmp_path / "mug.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    status, err = run_cli(capsys, "run", "grasp-sim", "--set", f"objects=['{mesh}']")
    assert status == 2 and len(err.splitlines()) == 1
    assert str(mesh) in err and "objects" in err
