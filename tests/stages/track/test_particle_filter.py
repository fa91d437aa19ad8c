import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import metrics, se3
from stages.push.objects import load_object
from stages.track.appearance import appearance_of
from stages.track.observation import image_cues, learn_hue
from stages.track.particle_filter import FilterParams, ParticleFilter

from .conftest import render

SLIDE = np.array([0.0, 0.0, 0.003, 0.0015, 0.0005, 0.0])  # per frame: 0.17° of yaw, 1.6 mm
FAST_SLIDE = np.array([0.0, 0.0, 0.01, 0.004, 0.0015, 0.0])  # 0.57°, 4.3 mm


def sliding(motion: np.ndarray, frames: int = 40):
    """Frames of a box sliding and turning on the table at a constant body-frame `motion` per frame."""
    model = load_object("box")
    poses = [se3.from_euler6([0.0, 0.0, 0.3, -0.03, -0.01, model.rest_height()])]
    for _ in range(frames - 1):
        poses.append(poses[-1] @ se3.from_euler6(motion))
    camera, images = render("box", poses)
    appearance = learn_hue(appearance_of(model), camera, image_cues(images[0], 1.0), poses[0])
    return model, np.stack(poses), camera, images, appearance


@pytest.fixture(scope="module")
def sliding_box():
    return sliding(SLIDE)


def track(sliding_box, motion, seed=0, **params):
    model, truth, camera, frames, appearance = sliding_box
    tracker = ParticleFilter(appearance, camera, FilterParams(**params), rng=seed)
    estimates = [tracker.start(truth[0], frames[0])] + [tracker.step(frame, motion) for frame in frames[1:]]
    errors = metrics.point_errors(np.stack([e.pose for e in estimates]), truth, appearance.surface_points)
    return estimates, errors


@pytest.mark.parametrize("seed", [0, 1])
def test_the_static_tracker_follows_a_slowly_sliding_box(sliding_box, seed):
    estimates, errors = track(sliding_box, np.eye(4), seed)
    travel = np.linalg.norm(sliding_box[1][-1, :3, 3] - sliding_box[1][0, :3, 3])
    assert travel > 0.06
    assert errors.mean() < 0.008 and errors.max() < 0.02, errors
    assert all(e.visual for e in estimates[1:]) and min(e.confidence for e in estimates) > 0.6


def test_on_a_fast_slide_a_correct_motion_model_tracks_better_than_none():
    fast = sliding(FAST_SLIDE, frames=30)
    static = np.mean([track(fast, np.eye(4), seed)[1].mean() for seed in range(3)])
    moving = np.mean([track(fast, se3.from_euler6(FAST_SLIDE), seed)[1].mean() for seed in range(3)])
    assert moving < 0.7 * static, (moving, static)


def test_below_the_threshold_the_motion_model_alone_moves_the_particles(sliding_box):
    model, truth, camera, frames, appearance = sliding_box
    blind = ParticleFilter(appearance, camera, FilterParams(confidence_threshold=1.0), rng=0)
    blind.start(truth[0], frames[0])
    before = blind.particles.copy()
    step = se3.from_euler6(SLIDE)
    estimate = blind.step(frames[1], step)
    np.testing.assert_allclose(estimate.particles, before @ step, atol=1e-12)  # no noise, no resampling
    np.testing.assert_allclose(estimate.pose, truth[0] @ step, atol=1e-12)
    assert not estimate.visual
    seeing = ParticleFilter(appearance, camera, FilterParams(confidence_threshold=0.0), rng=0)
    seeing.start(truth[0], frames[0])
    assert seeing.step(frames[1], step).visual
    assert np.ptp(seeing.particles[:, :3, 3], axis=0).max() > 1e-4  # perturbed


def test_same_seed_same_track(sliding_box):
    first, _ = track(sliding_box, np.eye(4), seed=3)
    second, _ = track(sliding_box, np.eye(4), seed=3)
    np.testing.assert_array_equal(np.stack([e.pose for e in first]), np.stack([e.pose for e in second]))


def test_bad_settings_are_refused_naming_the_key():
    with pytest.raises(InputError, match="filter.cue"):
        FilterParams(cue="sift")
    with pytest.raises(InputError, match="filter.particles"):
        FilterParams(particles=0)
