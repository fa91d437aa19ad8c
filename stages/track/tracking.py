"""One tracker over one recorded episode: the particle filter with a motion model, or pure prediction.

The tracker starts from the first observed pose (the paper initialises by recognition; ours is
the recording's noisy tracker pose) and learns the object's hues from the first frame there. The
*pure prediction* track is the learned motion model chained from that start with no image at all
(the paper's blue wireframe: Eq. (7) with n = 0 and no correction).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from stages.common import metrics
from stages.push.objects import ObjectModel
from stages.push.predictor import PushPredictor
from stages.track.appearance import Appearance
from stages.track.episodes import CameraEpisode
from stages.track.motion_models import LearnedMotion, motion_model
from stages.track.observation import image_cues, learn_hue
from stages.track.particle_filter import FilterParams, ParticleFilter

TRACKERS = ("static", "learned", "learned_sampling", "pure_prediction")


@dataclass(frozen=True)
class Track:
    """Per frame: the estimate, the confidence and whether the image was used; and the speed."""

    poses: np.ndarray  # (F, 4, 4)
    confidence: np.ndarray  # (F,)
    visual: np.ndarray  # (F,) bool
    particles: list[np.ndarray]  # per frame (P, 4, 4), kept only when asked for
    seconds: float  # tracking time, decoding excluded

    @property
    def fps(self) -> float:
        return (len(self.poses) - 1) / self.seconds if self.seconds > 0 else float("inf")


def track_episode(episode: CameraEpisode, model: ObjectModel, appearance: Appearance, tracker: str,
                  predictor: PushPredictor | None, params: FilterParams = FilterParams(), seed: int = 0,
                  keep_particles: bool = False) -> Track:
    """Run `tracker` (a name of TRACKERS) over every frame of `episode`."""
    if tracker not in TRACKERS:
        raise ValueError(f"unknown tracker '{tracker}' (known: {', '.join(TRACKERS)})")
    rng = np.random.default_rng(seed)
    start = episode.T_world_object_observed[0]
    if tracker == "pure_prediction":
        return _pure_prediction(episode, model, predictor, start, rng)
    moves = motion_model(tracker, predictor, model, episode.finger, episode.frames_per_step)
    images = episode.images()
    first = next(images)
    taught = learn_hue(appearance, episode.camera, image_cues(first, params.min_sigma_pixels), start)
    pf = ParticleFilter(taught, episode.camera, params, rng)
    estimates = [pf.start(start, first)]
    seconds = 0.0
    for frame, image in enumerate(images, start=1):
        began = time.perf_counter()
        motion = moves.motion(pf.pose, pf.particles, frame, rng)
        estimates.append(pf.step(image, motion))
        seconds += time.perf_counter() - began
    return Track(np.stack([e.pose for e in estimates]), np.array([e.confidence for e in estimates]),
                 np.array([e.visual for e in estimates]),
                 [e.particles for e in estimates] if keep_particles else [], seconds)


def _pure_prediction(episode: CameraEpisode, model: ObjectModel, predictor: PushPredictor | None,
                     start: np.ndarray, rng: np.random.Generator) -> Track:
    if predictor is None:
        raise ValueError("pure_prediction needs a fitted predictor")
    moves = LearnedMotion(predictor, model, episode.finger, episode.frames_per_step)
    poses = [start]
    began = time.perf_counter()
    for frame in range(1, len(episode.finger)):
        poses.append(poses[-1] @ moves.motion(poses[-1], None, frame, rng))
    frames = len(poses)
    return Track(np.stack(poses), np.zeros(frames), np.zeros(frames, dtype=bool), [], time.perf_counter() - began)


def step_errors(episode: CameraEpisode, track: Track, points: np.ndarray) -> np.ndarray:
    """E_t of Eq. (14) at every recorded step: the mean displacement (m) of the object's surface
    points between the tracked and the true pose."""
    return metrics.point_errors(track.poses[episode.step_frames], episode.T_world_object_true, points)
