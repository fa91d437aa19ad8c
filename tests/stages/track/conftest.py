"""Rendered frames of objects at known poses, from the push world's own camera."""

import numpy as np
import pytest

from stages.common import se3
from stages.push.camera import CameraParams
from stages.push.objects import load_object
from stages.push.world import PushWorld, WorldParams
from stages.track.observation import PinholeCamera


def render(name: str, poses: list[np.ndarray]) -> tuple[PinholeCamera, list[np.ndarray]]:
    """The calibrated camera and one 640x480 frame of object `name` at each pose."""
    with PushWorld(load_object(name), WorldParams(), camera=CameraParams(enabled=True)) as world:
        world.place_finger(np.array([0.5, 0.5, 0.02]))  # out of view
        frames = []
        for T in poses:
            world.place_object(T)
            frames.append(world.camera.render())
        camera = world.camera
        return PinholeCamera(camera.K, camera.T_world_camera, camera.params.width, camera.params.height), frames


@pytest.fixture(scope="session")
def box_at_rest():
    """A box resting at a known pose, its camera and one frame."""
    model = load_object("box")
    T = se3.from_euler6([0.0, 0.0, 0.4, 0.01, -0.02, model.rest_height()])
    camera, (image,) = render("box", [T])
    return model, T, camera, image
