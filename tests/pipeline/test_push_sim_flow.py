"""The push-sim flow: camera recordings, user meshes, and resuming an interrupted run."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pybullet_data
from mcap.reader import make_reader

from pipeline import config as configlib
from pipeline.cli import main
from pipeline.configs import PushSimConfig
from pipeline.engine import run_flow
from pipeline.home import cache_dir
from pipeline.stage import PARTIAL, sweep_partials
from schemas.channels import CHANNELS, PUSH_OPTIONAL_TOPICS, PUSH_REQUIRED_TOPICS

TINY_CAMERA = ["camera.enabled=true", "camera.width=80", "camera.height=60", "camera.focal_px=70.0", "camera.fps=15"]


def push_sim_config(*overrides):
    return configlib.to_dict(configlib.resolve(PushSimConfig, overrides=list(overrides)))


def test_camera_run_has_every_channel_with_a_schema_for_the_plain_reader(tmp_path):
    out = run_flow("push-sim", push_sim_config("trials=1", "batch_size=1", *TINY_CAMERA), tmp_path / "run",
                   show_progress=False)
    with open(out / "episodes" / "batch-0000.mcap", "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        push_topics = PUSH_REQUIRED_TOPICS | PUSH_OPTIONAL_TOPICS
        assert set(schemas) == push_topics
        assert all(schemas[topic].name == CHANNELS[topic].schema_name and schemas[topic].data for topic in push_topics)
        assert {channel.topic for _, channel, _ in reader.iter_messages()} == push_topics
    assert (out / "rerun" / "extract.rrd").is_file() and (out / "tables" / "push_steps.parquet").is_file()
    assert "| trials | 1 |" in (out / "report.md").read_text()


def test_a_user_urdf_can_be_pushed(tmp_path):
    duck = f"{pybullet_data.getDataPath()}/duck_vhacd.urdf"
    out = run_flow("push-sim", push_sim_config("trials=1", "batch_size=1", f"object={duck}"), tmp_path / "duck",
                   show_progress=False)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["stages"]["extract"]["summary"]["trials"] == 1


def test_a_missing_or_broken_mesh_exits_2_naming_it(tmp_path, capsys):
    assert main(["run", "push-sim", "--set", f"object={tmp_path / 'nothing.obj'}"]) == 2
    assert "nothing.obj" in capsys.readouterr().err
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot><link name='a'>")
    assert main(["run", "push-sim", "--set", f"object={broken}"]) == 2
    assert "broken.urdf" in capsys.readouterr().err


def test_killed_run_resumes_without_redoing_finished_batches(tmp_path, monkeypatch):
    out = tmp_path / "run"
    overrides = ["trials=6", "batch_size=1", "seed=11"]
    command = [str(Path(sys.executable).parent / "dexter"), "run", "push-sim", "--out", str(out), "--quiet",
               *[arg for o in overrides for arg in ("--set", o)]]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                               env=os.environ.copy())
    done_markers = lambda: sorted(cache_dir().glob("simulate/*/.complete.json"))  # noqa: E731
    before = set(done_markers())
    deadline = time.monotonic() + 120
    while len(set(done_markers()) - before) < 1 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = len(set(done_markers()) - before)
    assert 1 <= finished < 6, "the run should have been killed midway"

    run_flow("push-sim", push_sim_config(*overrides), out, show_progress=False, existing="resume")
    stages = json.loads((out / "manifest.json").read_text())["stages"]
    simulated = {name: stage for name, stage in stages.items() if name.startswith("simulate")}
    assert len(simulated) == 6
    assert sum(stage["cache_hit"] for stage in simulated.values()) == finished
    assert stages["extract"]["summary"]["trials"] == 6
    monkeypatch.setenv("DEXTER_HOME", str(tmp_path / "fresh-home"))  # nothing cached: the run uninterrupted
    whole = run_flow("push-sim", push_sim_config(*overrides), tmp_path / "whole", show_progress=False)
    for name in [*(f"episodes/{p.name}" for p in (whole / "episodes").glob("*.mcap")), "tables/push_steps.parquet",
                 "tables/trials.parquet"]:
        assert (out / name).read_bytes() == (whole / name).read_bytes(), name


def test_a_run_file_damaged_in_place_is_computed_again_not_served_from_the_cache(tmp_path):
    overrides = ["trials=1", "batch_size=1", "seed=21"]
    first = run_flow("push-sim", push_sim_config(*overrides), tmp_path / "first", show_progress=False)
    table, episode = first / "tables" / "trials.parquet", next((first / "episodes").glob("*.mcap"))
    intact_table, intact_episode = table.read_bytes(), episode.read_bytes()
    table.chmod(0o644)  # a run file is its cache object: damaging it damages the cache
    with open(table, "r+b") as handle:
        handle.truncate(len(intact_table) // 2)
    again = run_flow("push-sim", push_sim_config(*overrides), tmp_path / "again", show_progress=False)
    assert (again / "tables" / "trials.parquet").read_bytes() == intact_table
    stages = json.loads((again / "manifest.json").read_text())["stages"]
    assert not stages["extract"]["cache_hit"] and stages["simulate[0]"]["cache_hit"]
    episode.chmod(0o644)  # a flipped byte keeps the size: only a check of digests finds it
    with open(episode, "r+b") as handle:
        handle.seek(len(intact_episode) // 2)
        handle.write(bytes([intact_episode[len(intact_episode) // 2] ^ 0xFF]))
    verified = run_flow("push-sim", push_sim_config(*overrides), tmp_path / "verified", show_progress=False,
                        verify_cache=True)
    assert next((verified / "episodes").glob("*.mcap")).read_bytes() == intact_episode
    assert not json.loads((verified / "manifest.json").read_text())["stages"]["simulate[0]"]["cache_hit"]


def test_scratch_folders_of_dead_processes_are_swept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    host = socket.gethostname()
    stale = tmp_path / "simulate" / f"abc{PARTIAL}{host}-{dead.pid}"
    live = tmp_path / "simulate" / f"def{PARTIAL}{host}-{os.getpid()}"
    remote = tmp_path / "simulate" / f"ghi{PARTIAL}elsewhere-{dead.pid}"
    for folder in (stale, live, remote):
        folder.mkdir(parents=True)
    assert sweep_partials(tmp_path) == 1
    assert not stale.exists() and live.is_dir() and remote.is_dir()
