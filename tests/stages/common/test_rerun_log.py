"""Tests for the Rerun wrapper: files are complete, verified, and hold the data."""

from pathlib import Path

import numpy as np
import pytest

from dashboards.blueprints import FLOW_BLUEPRINTS, blueprint_for
from schemas.errors import InputError
from stages.common.rerun_log import (
    Blueprint,
    Recording,
    spatial_and_series_blueprint,
    summarize_rrd,
    verify_rrd,
)

STEPS = 10
K = np.array([[100.0, 0.0, 32.0], [0.0, 100.0, 24.0], [0.0, 0.0, 1.0]])


def write_demo(path: Path, recording_id: str = "test-ep0") -> None:
    """A box moving over STEPS steps, a tetrahedron mesh, scalars, a camera and text."""
    blueprint = spatial_and_series_blueprint(image_origin="camera", text_origin="log")
    with Recording(path, "dexter-test", recording_id, blueprint=blueprint) as rec:
        rec.box("world/object", half_sizes=(0.05, 0.05, 0.02), color=(200, 80, 40))
        rec.mesh(
            "world/model",
            vertices=[[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
            faces=[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            color=(90, 90, 220),
        )
        rec.pinhole("camera", K, width=64, height=48)
        rec.series_style("metrics/error", "position error", color=(255, 0, 0))
        for step in range(STEPS):
            rec.set_time(step, 0.1 * step)
            rec.pose("world/object", (0.01 * step, 0.0, 0.02), (0.0, 0.0, 0.0, 1.0))
            rec.points("world/contacts", [[0.01 * step, 0.05, 0.0]], color=(0, 255, 0), radii=0.005)
            rec.scalar("metrics/error", 1.0 / (step + 1))
            rec.bar_chart("touch/ff", np.arange(24.0) * step, color=(60, 180, 75))
        rec.line_strip("world/finger/path", [[0, 0, 0], [0.05, 0, 0], [0.1, 0.01, 0]], color=(0, 0, 255))
        rec.frame("world/gripper", (0.0, 0.0, 0.2), (1.0, 0.0, 0.0, 0.0), axis_length=0.05)
        rec.image("camera/image", np.full((48, 64, 3), (255, 0, 0), dtype=np.uint8))
        rec.set_time(STEPS, 0.1 * STEPS)
        rec.image("camera/image", np.full((48, 64), 128, dtype=np.uint8))
        rec.text("log", "push finished")


def test_recording_is_verified_and_holds_the_data(tmp_path: Path) -> None:
    path = tmp_path / "out" / "demo.rrd"
    write_demo(path)

    assert path.is_file()
    assert [p.name for p in path.parent.iterdir()] == ["demo.rrd"], "temporary file left behind"
    verify_rrd(path)

    summary = summarize_rrd(path)
    assert (summary.application_id, summary.recording_id) == ("dexter-test", "test-ep0")
    assert summary.has_blueprint
    assert summary.timelines == {"step", "time"}, "log_time must be off; step and time always set together"
    assert {
        "/world/object",
        "/world/model",
        "/world/contacts",
        "/world/finger/path",
        "/world/gripper",
        "/camera",
        "/camera/image",
        "/metrics/error",
        "/log",
    } <= summary.entity_paths
    assert summary.temporal_rows["/world/object"] == STEPS
    assert summary.temporal_rows["/metrics/error"] == STEPS
    assert summary.temporal_rows["/touch/ff"] == STEPS
    assert summary.temporal_rows["/camera/image"] == 2
    assert "/world/model" not in summary.temporal_rows, "mesh is static"
    assert "/world/gripper" not in summary.temporal_rows, "a planned frame is static"


def test_two_recordings_interleaved_in_one_thread(tmp_path: Path) -> None:
    with Recording(tmp_path / "a.rrd", "dexter-test", "a") as a, Recording(tmp_path / "b.rrd", "dexter-test", "b") as b:
        for step in range(3):
            a.set_time(step, step * 0.1)
            b.set_time(step, step * 0.1)
            a.scalar("metrics/a", step)
            b.scalar("metrics/b", -step)
            b.scalar("metrics/b2", step)

    summary_a, summary_b = summarize_rrd(tmp_path / "a.rrd"), summarize_rrd(tmp_path / "b.rrd")
    assert summary_a.temporal_rows == {"/metrics/a": 3}
    assert summary_b.temporal_rows == {"/metrics/b": 3, "/metrics/b2": 3}


def test_failed_block_leaves_previous_file_untouched(tmp_path: Path) -> None:
    path = tmp_path / "demo.rrd"
    path.write_bytes(b"previous")
    with pytest.raises(ZeroDivisionError), Recording(path, "dexter-test", "broken") as rec:
        rec.set_time(0, 0.0)
        rec.scalar("metrics/error", 1.0)
        rec.scalar("metrics/error", 1 / 0)
    assert path.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["demo.rrd"], "temporary file left behind"

    fresh = tmp_path / "fresh" / "demo.rrd"
    with pytest.raises(ZeroDivisionError), Recording(fresh, "dexter-test", "broken"):
        raise ZeroDivisionError
    assert list(fresh.parent.iterdir()) == []


def test_misuse_raises_instead_of_dropping_data(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="set_time"), Recording(tmp_path / "x.rrd", "dexter-test", "x") as rec:
        rec.scalar("metrics/error", 1.0)
    with pytest.raises(ValueError), Recording(tmp_path / "x.rrd", "dexter-test", "x") as rec:
        rec.set_time(0, 0.0)
        rec.points("world/contacts", [[0.0, 1.0]])
    with pytest.raises(ValueError, match="uint8"), Recording(tmp_path / "x.rrd", "dexter-test", "x") as rec:
        rec.set_time(0, 0.0)
        rec.image("camera/image", np.zeros((4, 4, 3), dtype=np.float32))
    with pytest.raises(RuntimeError, match="not open"):
        rec.set_time(1, 0.1)
    assert not (tmp_path / "x.rrd").exists()


def test_verify_rrd_rejects_a_non_rrd_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not an rrd file")
    with pytest.raises(RuntimeError, match="rerun rrd verify failed"):
        verify_rrd(bad)


def test_every_flow_has_a_blueprint() -> None:
    for flow in FLOW_BLUEPRINTS:
        assert isinstance(blueprint_for(flow), Blueprint)
    with pytest.raises(InputError, match="push-sim"):
        blueprint_for("no-such-flow")
