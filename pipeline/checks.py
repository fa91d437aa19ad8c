"""Checks of a flow's inputs that run before Prefect starts, so bad input fails in milliseconds."""

from __future__ import annotations

from pathlib import Path

from schemas.channels import PUSH_REQUIRED_TOPICS
from schemas.errors import InputError
from stages.common.mcap_io import RecordingReader


def check_push_recordings(run_dir: Path) -> None:
    """Every `episodes/*.mcap` of `run_dir` opens and has the push channels with their schemas.

    Reads only the files' summaries, never their messages.
    """
    found = sorted((Path(run_dir) / "episodes").glob("*.mcap"))
    if not found:
        raise InputError("no recordings (episodes/*.mcap) to re-process", source=run_dir, field="episodes")
    for path in found:
        with RecordingReader(path) as reader:
            reader.require(PUSH_REQUIRED_TOPICS)


def check_camera_recordings(run_dir: Path) -> None:
    """As `check_push_recordings`, and every recording has the camera's calibration, images and pose."""
    from stages.track.episodes import CAMERA_TOPICS

    check_push_recordings(run_dir)
    for path in sorted((Path(run_dir) / "episodes").glob("*.mcap")):
        with RecordingReader(path) as reader:
            reader.require(CAMERA_TOPICS)
