"""The composite renderer draws the same scene as TinyRenderer drawing every frame whole."""

import cv2
import numpy as np
import pytest

from stages.common import se3
from stages.common.bullet import pybullet
from stages.push.camera import CameraParams
from stages.push.objects import load_object
from stages.push.world import PushWorld, WorldParams


def frame(renderer: str, name: str, occluder: str) -> tuple[np.ndarray, tuple | None]:
    """One 640x480 frame of `name` tilted on the table, the finger beside it, and the occluder
    before it or under the table, in view were the table not there; with the window the composite
    renderer drew."""
    camera = CameraParams(enabled=True, renderer=renderer, occluder=True)
    with PushWorld(load_object(name), WorldParams(), camera=camera) as world:
        world.place_object(se3.from_euler6([0.3, 0.0, 0.6, 0.03, -0.02, 0.06]))
        world.place_finger(np.array([-0.12, 0.04, 0.02]))
        world.place_occluder(np.array([0.03, -0.02, 0.0]))
        if occluder == "under the table":
            pybullet.resetBasePositionAndOrientation(world.occluder, [0.0, 0.0, -0.1], [0, 0, 0, 1],
                                                     physicsClientId=world.client)
        return world.camera.render(), world.camera._moving_window()


def edge_agreement(a: np.ndarray, b: np.ndarray) -> float:
    """Share of either image's Canny edge pixels that have an edge of the other within 1 pixel."""
    edges_a, edges_b = (cv2.Canny(cv2.cvtColor(x, cv2.COLOR_BGR2GRAY), 50, 150) > 0 for x in (a, b))
    near_a, near_b = (cv2.dilate(e.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0 for e in (edges_a, edges_b))
    return min((edges_a & near_b).sum() / edges_a.sum(), (edges_b & near_a).sum() / edges_b.sum())


@pytest.mark.parametrize("name", ["box", "polyflap"])
@pytest.mark.parametrize("occluder", ["before the object", "under the table"])
def test_the_composite_renderers_edges_match_tinyrenderers_on_the_same_scene(name, occluder):
    whole, _ = frame("tiny", name, occluder)
    composite, window = frame("composite", name, occluder)
    assert edge_agreement(whole, composite) > 0.99
    # the table is not drawn again: only a window around the moving bodies is
    assert window[2] * window[3] < 0.5 * whole.shape[0] * whole.shape[1]
    # and nothing under the table shows through it, though the composite renderer hides the table
    assert np.abs(whole.astype(int) - composite.astype(int)).max(axis=2).mean() < 0.5
