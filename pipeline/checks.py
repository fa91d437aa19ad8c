"""Checks of a flow's inputs that run before Prefect starts, so bad input fails in milliseconds."""

from __future__ import annotations

from pathlib import Path

from schemas.channels import GRASP_TOPICS, PUSH_REQUIRED_TOPICS
from schemas.errors import InputError
from stages.common.mcap_io import RecordingReader


GRASP_RECORDINGS = "grasps-*.mcap"
"""File names of the grasp recordings of `simulate-grasps` in a run's `episodes/`."""

PLANNED_RECORDINGS = "planned-*.mcap"
"""File names of the executed plans of `simulate-planned`: grasps too, but of the planner, kept
apart from the grasp data sets."""

TOUCH_RECORDINGS = "touch-*.mcap"
"""File names of imported real grasps (`import-bts3`). Every other `*.mcap` in `episodes/` is a push
recording."""


def push_recordings_in(run_dir: Path) -> list[Path]:
    """The push recordings of a run folder, sorted."""
    episodes = Path(run_dir) / "episodes"
    others = {path for pattern in (GRASP_RECORDINGS, PLANNED_RECORDINGS, TOUCH_RECORDINGS)
              for path in episodes.glob(pattern)}
    return sorted(path for path in episodes.glob("*.mcap") if path not in others)


def grasp_recordings_in(run_dir: Path) -> list[Path]:
    """The grasp recordings of a run folder, sorted."""
    return sorted((Path(run_dir) / "episodes").glob(GRASP_RECORDINGS))


def check_push_recordings(run_dir: Path) -> None:
    """Every push recording of `run_dir` opens and has the push channels with their schemas.

    Reads only the files' summaries, never their messages.
    """
    _check_recordings(run_dir, push_recordings_in(run_dir), "episodes/*.mcap", PUSH_REQUIRED_TOPICS)


def check_grasp_recordings(run_dir: Path) -> None:
    """Every grasp recording (`episodes/grasps-*.mcap`) of `run_dir` opens and has the grasp channels."""
    _check_recordings(run_dir, grasp_recordings_in(run_dir), f"episodes/{GRASP_RECORDINGS}", GRASP_TOPICS)


def _check_recordings(run_dir: Path, found: list[Path], pattern: str, topics: frozenset[str]) -> None:
    if not found:
        raise InputError(f"no recordings ({pattern}) to re-process", source=run_dir, field="episodes")
    for path in found:
        with RecordingReader(path) as reader:
            reader.require(topics)


def check_camera_recordings(run_dir: Path) -> None:
    """As `check_push_recordings`, and some recording has the camera's calibration, images and
    pose (the others, e.g. forward-model training pushes, are left out of tracking)."""
    from stages.track.episodes import CAMERA_TOPICS

    check_push_recordings(run_dir)
    paths = push_recordings_in(run_dir)
    filmed = [path for path in paths if has_camera(path)]
    if not filmed:
        with RecordingReader(paths[0]) as reader:
            reader.require(CAMERA_TOPICS)  # names the first missing channel


def has_camera(path: Path) -> bool:
    """Whether a recording has the camera's channels."""
    from stages.track.episodes import CAMERA_TOPICS

    with RecordingReader(path) as reader:
        return set(CAMERA_TOPICS) <= set(reader.channels())
