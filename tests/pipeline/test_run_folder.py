"""A run writes only into an empty folder or, resumed, its own: never among another run's files."""

import json

import pytest

from pipeline.cli import main
from pipeline.run_folder import prepare_run_folder
from schemas.errors import InputError

CONFIG = {"trials": 4, "seed": 5, "world": {"ground_friction": 0.5}}


def old_run(folder, flow="push-sim", config=CONFIG):
    (folder / "episodes").mkdir(parents=True)
    (folder / "episodes" / "push-batch-0000.mcap").write_bytes(b"recorded")
    (folder / "manifest.json").write_text(json.dumps({"flow": flow, "config": config, "stages": {}}))
    return folder


def test_an_absent_or_empty_folder_is_made_ready(tmp_path):
    prepare_run_folder(tmp_path / "new" / "run", "push-sim", CONFIG)
    assert (tmp_path / "new" / "run").is_dir()
    prepare_run_folder(tmp_path / "new" / "run", "push-sim", CONFIG)  # still empty


def test_a_folder_with_another_runs_files_is_refused_and_kept(tmp_path):
    run = old_run(tmp_path / "run")
    with pytest.raises(InputError, match="run of flow 'push-sim'.*--resume.*--overwrite") as error:
        prepare_run_folder(run, "push-sim", {**CONFIG, "seed": 6})
    assert error.value.field == "--out"
    assert (run / "episodes" / "push-batch-0000.mcap").read_bytes() == b"recorded"
    loose = tmp_path / "loose"
    loose.mkdir()
    (loose / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="no manifest"):
        prepare_run_folder(loose, "push-sim", CONFIG)


def test_resume_continues_only_the_same_flow_and_config(tmp_path):
    run = old_run(tmp_path / "run")
    prepare_run_folder(run, "push-sim", json.loads(json.dumps(CONFIG)), "resume")
    with pytest.raises(InputError, match="'seed' differs"):
        prepare_run_folder(run, "push-sim", {**CONFIG, "seed": 6}, "resume")
    with pytest.raises(InputError, match="flow 'push-sim', not 'demo'"):
        prepare_run_folder(run, "demo", CONFIG, "resume")
    assert (run / "episodes" / "push-batch-0000.mcap").is_file()


def test_overwrite_empties_the_folder_but_never_the_recordings_it_reprocesses(tmp_path):
    run = old_run(tmp_path / "run")
    with pytest.raises(InputError, match="--from folder"):
        prepare_run_folder(run, "track", CONFIG, "overwrite", from_dir=run / "episodes" / "..")
    assert (run / "episodes" / "push-batch-0000.mcap").is_file()
    prepare_run_folder(run, "push-sim", {**CONFIG, "seed": 6}, "overwrite", from_dir=tmp_path / "elsewhere")
    assert list(run.iterdir()) == []


def test_a_file_or_an_unwritable_place_is_refused(tmp_path):
    afile = tmp_path / "file"
    afile.write_text("x")
    with pytest.raises(InputError, match="is a file"):
        prepare_run_folder(afile, "push-sim", CONFIG)
    with pytest.raises(InputError, match="cannot be written") as error:
        prepare_run_folder(afile / "run", "push-sim", CONFIG)
    assert error.value.field == "--out"


def test_the_cli_refuses_a_used_folder_in_one_line(tmp_path, capsys):
    run = old_run(tmp_path / "run")
    assert main(["run", "push-sim", "--out", str(run), "--set", "trials=2", "--set", "seed=6", "--quiet"]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and str(run) in error and "--out" in error
    assert main(["run", "push-sim", "--out", str(run), "--resume", "--set", "trials=2", "--quiet"]) == 2
    assert "differs" in capsys.readouterr().err
