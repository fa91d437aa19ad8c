"""Wiring shared by the push flows: simulate batches of trials, or take recordings from `--from`."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from pipeline.checks import check_push_recordings, push_recordings_in
from pipeline.configs import PushRecordingConfig
from pipeline.run import RunContext
from stages.push.camera import CameraParams
from stages.push.simulate import DEFAULT_DATASET, simulate_batch


@dataclass(frozen=True)
class DatasetPart:
    """Trials of one object and push family that belong to a data set of the run."""

    dataset: str
    object: str
    family: str
    trial_ids: list[int]
    flange_angles: list[float] | None = None
    camera: CameraParams | None = None  # None: the config's camera


def recordings_from(ctx: RunContext) -> list[Path]:
    """The push recordings of the `--from` run folder, checked and registered by content."""
    check_push_recordings(ctx.from_dir)
    return ctx.digest_files(push_recordings_in(ctx.from_dir))


def push_recordings(ctx: RunContext, config: PushRecordingConfig) -> list[Path]:
    """The run's push recordings: re-used from `--from DIR/episodes`, or simulated from the config."""
    if ctx.from_dir is not None:
        return recordings_from(ctx)
    part = DatasetPart(DEFAULT_DATASET, config.object, config.family, list(range(config.trials)))
    return simulate_parts(ctx, [part], config)


def simulate_parts(ctx: RunContext, parts: list[DatasetPart], config: PushRecordingConfig) -> list[Path]:
    """Simulate data sets batch by batch; returns the recordings.

    Each batch is its own cached stage, so an interrupted run resumes without redoing the
    batches it finished, and batches fan out over the runner's workers.
    """
    handles, index = [], 0
    for part in parts:
        ids = part.trial_ids
        for start in range(0, len(ids), config.batch_size):
            label = f"{index}" if part.dataset == DEFAULT_DATASET else f"{part.dataset}:{index}"
            handles.append(ctx.submit(
                f"simulate[{label}]", simulate_batch,
                {"batch": index, "trials": ids[start:start + config.batch_size], "object": part.object,
                 "family": part.family, "seed": config.seed, "world": asdict(config.world),
                 "noise": asdict(config.noise), "camera": asdict(part.camera or config.camera), "dataset": part.dataset,
                 "flange_angles": part.flange_angles}))
            index += 1
    outputs = ctx.wait(handles, label="simulate")
    return [path for output in outputs for path in output.values() if path.suffix == ".mcap"]
