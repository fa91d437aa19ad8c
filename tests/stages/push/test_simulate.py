from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from schemas.channels import CHANNELS, PUSH_REQUIRED_TOPICS
from schemas.errors import InputError
from stages.common import se3
from stages.common.mcap_io import RecordingReader
from stages.push.camera import CameraParams
from stages.push.noise import NoiseParams
from stages.push.extract import extract_push
from stages.push.objects import load_object
from stages.push.simulate import TRIAL_WINDOW_NS, simulate_batch
from stages.push.world import PushWorld, WorldParams

WEDGE = Path(__file__).parents[3] / "datasets" / "objects" / "wedge.obj"

TINY_CAMERA = asdict(CameraParams(enabled=True, width=80, height=60, focal_px=70.0, fps=15, occluder=True))


def simulate(out, trials=(0,), seed=0, object="box", camera=None, world=None):
    simulate_batch(out, {}, batch=0, trials=list(trials), object=object, family="random", seed=seed,
                   world=world or asdict(WorldParams()), noise=asdict(NoiseParams()), camera=camera)
    return out / "episodes" / "batch-0000.mcap"


def test_same_seed_gives_identical_recordings_and_tables(tmp_path):
    first, second = simulate(tmp_path / "a", trials=(0, 1)), simulate(tmp_path / "b", trials=(0, 1))
    assert first.read_bytes() == second.read_bytes()
    extract_push(tmp_path / "a", {"episodes": [first]})
    extract_push(tmp_path / "b", {"episodes": [second]})
    for table in ("push_steps", "trials"):
        assert (tmp_path / "a" / "tables" / f"{table}.parquet").read_bytes() == \
               (tmp_path / "b" / "tables" / f"{table}.parquet").read_bytes()
    other = simulate(tmp_path / "c", trials=(0, 1), seed=1)
    assert other.read_bytes() != first.read_bytes()


def test_a_batch_whose_pushes_never_touch_the_object_stops_naming_it(tmp_path, monkeypatch):
    summary = simulate_batch(tmp_path / "a", {}, batch=0, trials=[0], object="box", family="random", seed=0,
                             world=asdict(WorldParams()), noise=asdict(NoiseParams()))
    assert summary["touched"] == 1
    monkeypatch.setattr(PushWorld, "in_contact", lambda self: False)
    with pytest.raises(InputError, match="touched the object in none of 2 pushes") as error:
        simulate(tmp_path / "b", trials=(0, 1))
    assert error.value.source == "box" and error.value.field == "object"


def test_two_recordings_of_one_trial_id_are_refused_not_merged(tmp_path):
    first, second = simulate(tmp_path / "a", trials=(0,)), simulate(tmp_path / "b", trials=(0,), seed=1)
    with pytest.raises(InputError, match="trial 0 is also in batch-0000.mcap") as error:
        extract_push(tmp_path / "out", {"episodes": [first, second]})
    assert error.value.field == "trial/*"
    assert not (tmp_path / "out" / "tables").exists()


def test_trial_randomness_does_not_depend_on_the_batch(tmp_path):
    together = simulate(tmp_path / "a", trials=(0, 1))
    alone = simulate(tmp_path / "b", trials=(1,))
    assert RecordingReader(together).messages("/push/plan").__iter__().__next__()[2]["trial"] == 0
    plan_together = [m for _, _, m in RecordingReader(together).messages("/push/plan") if m["trial"] == 1]
    plan_alone = [m for _, _, m in RecordingReader(alone).messages("/push/plan")]
    assert plan_together == plan_alone


def test_recording_has_every_channel_step_and_window(tmp_path):
    path = simulate(tmp_path, trials=(0, 3))
    reader = RecordingReader(path)
    assert set(reader.channels()) == set(PUSH_REQUIRED_TOPICS)
    assert all(reader.channels()[t] == CHANNELS[t].schema_name for t in PUSH_REQUIRED_TOPICS)
    counts = reader.message_counts()
    assert counts["/object/pose"] == counts["/object/pose_true"] == counts["/finger/pose"] == 2 * 151
    t_ns, sequence, _, _ = reader.poses("/object/pose_true")
    trial_three = t_ns >= 3 * TRIAL_WINDOW_NS
    assert sequence[trial_three].tolist() == list(range(151))
    assert sorted(reader.metadata()) == ["batch", "trial/000000", "trial/000003"]


def test_observed_pose_is_the_true_pose_plus_millimetre_noise(tmp_path):
    path = simulate(tmp_path)
    extract_push(tmp_path, {"episodes": [path]})
    steps = pd.read_parquet(tmp_path / "tables" / "push_steps.parquet")
    error = np.linalg.norm(steps[["object_x", "object_y", "object_z"]].to_numpy()
                           - steps[["true_object_x", "true_object_y", "true_object_z"]].to_numpy(), axis=1)
    assert 0.001 < np.median(error) < 0.003
    trials = pd.read_parquet(tmp_path / "tables" / "trials.parquet")
    assert bool(trials["moved"].iloc[0]) and steps["contact"].any()


def test_camera_recording_has_frames_calibration_and_pose(tmp_path):
    path = simulate(tmp_path, camera=TINY_CAMERA)
    reader = RecordingReader(path)
    counts = reader.message_counts()
    assert counts["/camera/image"] == 151 and counts["/camera/calibration"] == 1 and counts["/tf"] == 1
    _, _, calibration = next(reader.messages("/camera/calibration"))
    assert (calibration.width, calibration.height) == (80, 60)
    assert np.allclose(np.reshape(calibration.K, (3, 3)), [[70, 0, 39.5], [0, 70, 29.5], [0, 0, 1]])
    _, _, image = next(reader.messages("/camera/image"))
    frame = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
    assert frame.shape == (60, 80, 3) and image.format == "jpeg"
    assert frame.std() > 5.0  # a rendered scene, not a blank frame


def test_pose_readback_undoes_the_centre_of_mass_offset():
    model = load_object("box")
    params = WorldParams(com_offset=(0.03, -0.01, 0.0))
    T = se3.from_euler6(np.array([0.0, 0.0, 0.7, 0.1, 0.2, model.rest_height()]))
    with PushWorld(model, params) as world:
        world.place_object(T)
        assert np.allclose(world.object_pose(), T, atol=1e-9)


def test_a_wedge_left_alone_stays_on_its_base():
    """Its bounding-box centre lies on its slanted face: a mass there would tip it over."""
    model = load_object(str(WEDGE))
    with PushWorld(model, WorldParams()) as world:
        world.place_object(se3.from_euler6(np.array([0.0, 0.0, 0.3, 0.0, 0.0, model.rest_height()])))
        world.settle(3.0)
        assert world.object_pose()[2, 2] > np.cos(np.radians(1.0))


@pytest.mark.parametrize("offset, direction", [((0.06, 0.0, 0.0), 1), ((-0.06, 0.0, 0.0), -1)])
def test_a_push_off_centre_turns_the_box_the_way_physics_says(offset, direction):
    """Pushing a box along +y on its -y face, right of centre turns it anticlockwise, left clockwise."""
    model = load_object("box")
    T = se3.from_euler6(np.array([0.0, 0.0, 0.0, 0.0, 0.0, model.rest_height()]))
    with PushWorld(model, WorldParams(ground_friction_variation=0.0)) as world:
        world.place_object(T)
        start = np.array([offset[0], -0.1, 0.03])
        world.place_finger(start)
        for k in range(1, 121):
            world.move_finger(start + np.array([0.0, 0.1 * k / 120, 0.0]))
            world.step(16)
        yaw = se3.to_euler6(world.object_pose())[2]
    assert direction * yaw > np.radians(3.0)


def test_motion_blur_smears_only_moving_frames(tmp_path):
    def frames(blur):
        camera = {**TINY_CAMERA, "occluder": False, "blur_subframes": blur}
        still = asdict(WorldParams(com_offset=(0.0, 0.0, 0.0)))  # the box rests without settling
        reader = RecordingReader(simulate(tmp_path / f"blur{blur}", camera=camera, world=still))
        return [cv2.imdecode(np.frombuffer(m.data, np.uint8), cv2.IMREAD_COLOR)
                for _, _, m in reader.messages("/camera/image")]

    sharp, blurred = frames(1), frames(3)
    assert np.array_equal(sharp[3], blurred[3])  # 0.2 s: the finger still holds, nothing moves
    moving = [k for k in range(len(sharp)) if not np.array_equal(sharp[k], sharp[k - 1])]
    assert moving and any(not np.array_equal(sharp[k], blurred[k]) for k in moving)
