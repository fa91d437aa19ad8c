import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from stages.common import se3
from stages.push import frames
from stages.push.objects import load_object


def scene(yaw_world=0.0, shift=(0.0, 0.0)):
    """A box pose and a finger path, both rotated by `yaw_world` about the world z axis and shifted."""
    T_world = se3.from_euler6(np.array([0.0, 0.0, yaw_world, shift[0], shift[1], 0.0]))
    T_object = T_world @ se3.from_euler6(np.array([[0.05, -0.02, 0.4, 0.01, 0.02, 0.05]] * 3))
    finger = se3.transform_points(T_world, np.array([[-0.2, 0.0, 0.04], [-0.198, 0.0005, 0.04],
                                                     [-0.196, 0.001, 0.04]]))
    return T_object, finger


@settings(max_examples=25, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_every_feature_is_the_same_wherever_and_however_turned_the_scene_is(yaw, x, y):
    model = load_object("box")
    reference, moved = scene(), scene(yaw, (x, y))
    for (T, finger) in (reference, moved):
        assert T.shape == (3, 4, 4)
    def features(T, finger):
        yaw_push = frames.push_yaw(finger)
        T_B_Bl, gap = frames.contact_frames(model, T[:-1], finger[:-1], 0.01)
        return np.concatenate([
            frames.global_features(T[:-1], finger[:-1], finger[1:], yaw_push).ravel(),
            frames.local_features(T_B_Bl, gap, T[:-1], finger[:-1], finger[1:]).ravel(),
            frames.shape_features(T[:-1], frames.shape_frames(model)).ravel()])
    assert np.allclose(features(*reference), features(*moved), atol=1e-9)


def test_contact_frame_sits_on_the_surface_facing_the_finger():
    model = load_object("box")  # half extents 0.1 x 0.06 x 0.05
    T = se3.from_euler6(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.05]]))
    T_B_Bl, gap = frames.contact_frames(model, T, np.array([[-0.15, 0.01, 0.06]]), finger_radius=0.01)
    assert np.allclose(T_B_Bl[0, :3, 3], [-0.1, 0.01, 0.01])
    assert np.allclose(T_B_Bl[0, :3, 2], [-1.0, 0.0, 0.0])
    assert gap[0] == pytest.approx(0.04)
    assert np.allclose(T_B_Bl[0, :3, :3].T @ T_B_Bl[0, :3, :3], np.eye(3))
    # A finger inside the box: negative gap, normal out through the nearest face.
    _, inside_gap = frames.contact_frames(model, T, np.array([[-0.095, 0.0, 0.05]]), finger_radius=0.01)
    assert inside_gap[0] == pytest.approx(-0.015)


def test_motion_in_frames_round_trips_and_keeps_the_rotation_angle():
    rng = np.random.default_rng(0)
    body = se3.from_euler6(rng.normal(scale=0.1, size=(5, 6)))
    T_B_X = se3.from_euler6(rng.normal(scale=0.5, size=(5, 6)))
    seen = frames.motion_in_frames(body, T_B_X)
    assert np.allclose(T_B_X @ seen @ se3.inverse(T_B_X), body)
    assert np.allclose(se3.rotation_angle(seen), se3.rotation_angle(body))


@pytest.mark.parametrize("name, count", [("polyflap", 3), ("box", 4), ("small_box", 4), ("cylinder", 4),
                                         ("linked_cylinders", 8)])
def test_shape_frames_sit_on_the_object(name, count):
    model = load_object(name)
    positions = frames.shape_frames(model)[:, :3, 3]
    assert len(positions) == count
    assert np.all(np.abs(positions) <= model.half_extents() + 1e-9)


@pytest.mark.parametrize("tilt", [0.0, 0.4, np.pi / 2])
def test_levelled_frames_point_up_wherever_the_object_is_tilted(tilt):
    model = load_object("cylinder")
    T = se3.from_euler6(np.array([[tilt, 0.2, 0.7, 0.1, 0.0, 0.05]]))
    T_B_S = frames.shape_frames(model)
    levelled = frames.levelled_frames(T, T_B_S)[0]
    world = T[0] @ levelled
    np.testing.assert_allclose(world[:, :3, 2], np.broadcast_to([0.0, 0.0, 1.0], (len(T_B_S), 3)), atol=1e-12)
    np.testing.assert_allclose(levelled[:, :3, :3].swapaxes(1, 2) @ levelled[:, :3, :3],
                               np.broadcast_to(np.eye(3), (len(T_B_S), 3, 3)), atol=1e-12)
    np.testing.assert_allclose(levelled[:, :3, 3], T_B_S[:, :3, 3])
