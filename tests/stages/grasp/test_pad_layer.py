import math

import numpy as np
import pytest

from stages.common import se3
from stages.common.bullet import pybullet
from stages.grasp import hand
from stages.grasp.objects import grasp_object
from stages.grasp.pad_layer import layer_forces
from stages.grasp.tactile import PROXIMAL, TactileParams, texel_centres
from stages.grasp.world import GraspWorld

STIFFNESS = TactileParams().layer_stiffness
AREA = PROXIMAL.pitch**2


def test_the_layer_carries_the_whole_force_and_spreads_it_over_the_nearest_texels():
    gaps = np.array([0.0, 1e-4, 5e-4, 2e-3, np.inf])
    forces = layer_forces(gaps, 6.0, STIFFNESS, AREA)
    assert forces.sum() == pytest.approx(6.0)
    assert np.all(np.diff(forces[:4]) <= 0) and forces[-1] == 0.0  # nearer carries more, out of reach nothing
    depth = forces[0] / (STIFFNESS * AREA)  # the first texel sinks by the depth itself
    np.testing.assert_allclose(forces, STIFFNESS * AREA * np.maximum(depth - np.nan_to_num(gaps, posinf=1.0), 0.0))
    harder = layer_forces(gaps, 60.0, STIFFNESS, AREA)
    assert (harder > 0).sum() > (forces > 0).sum()  # a harder press widens the footprint
    assert not layer_forces(gaps, 0.0, STIFFNESS, AREA).any()
    assert not layer_forces(np.full(3, np.inf), 5.0, STIFFNESS, AREA).any()


def test_a_flat_face_loads_the_pad_evenly_and_a_cylinder_along_a_stripe():
    centres = texel_centres(PROXIMAL)
    flat = layer_forces(np.zeros(len(centres)), 10.0, STIFFNESS, AREA)
    np.testing.assert_allclose(flat, 10.0 / len(centres))
    radius, axis_row = 0.035, 0.024  # a cylinder across the pad, its axis over the pad's middle
    along = centres[:, 0] - axis_row
    gaps = radius - np.sqrt(np.maximum(radius**2 - along**2, 0.0))
    image = layer_forces(gaps - gaps.min(), 10.0, STIFFNESS, AREA).reshape(PROXIMAL.rows, PROXIMAL.cols)
    loaded_rows = np.flatnonzero(image.sum(axis=1) > 0)
    assert 2 <= len(loaded_rows) <= 5 and np.all(image[loaded_rows] > 0)  # a stripe: a few rows, every column


def _press(name: str, turn: np.ndarray, depth: float, params: TactileParams = TactileParams()) -> np.ndarray:
    """finger2's proximal pad's noiseless reading with the object pressed on it: the object turned
    by `turn` in the segment's frame, its surface `depth` (m) from the pad's face, pushed on."""
    model = grasp_object(name)
    with GraspWorld(model, tactile=params) as world:
        world.place_hand(se3.from_euler6([0.0, 0.0, 0.0, 0.0, 0.0, 0.5]))
        world.preshape(0.0, -math.pi / 2, 0.0)  # every finger flat, outwards: the pads face up, nothing near
        world.step(0.1)
        pad = next(p for p in hand.PADS if p.name == "finger2_proximal")
        state = pybullet.getLinkState(world.hand, world._links[pad.link], computeForwardKinematics=True,
                                      physicsClientId=world.client)
        T_world_link = se3.from_pos_quat(np.array(state[4]), np.array(state[5]))
        T_link_object = np.eye(4)
        T_link_object[:3, :3] = turn
        T_link_object[:3, 3] = [hand.SEGMENT_THICKNESS / 2 + depth, 0.0, pad.start + pad.shape.size[0] / 2]
        pybullet.setGravity(0.0, 0.0, 0.0, physicsClientId=world.client)
        world.place_object(T_world_link @ T_link_object)
        world.push_object(-20.0 * T_world_link[:3, 0], 0.1)
        return world.tactile()[pad.name]


def test_in_the_grasp_world_a_box_face_reads_as_a_patch_and_a_cylinder_as_a_stripe():
    patch = _press("box", se3.from_euler6([0, math.pi / 2, 0, 0, 0, 0])[:3, :3], 0.06)  # its 80 × 60 mm face flat on it
    stripe = _press("cylinder", se3.from_euler6([-math.pi / 2, 0, 0, 0, 0, 0])[:3, :3], 0.035)  # axis across it
    pressed_patch, pressed_stripe = patch > 15, stripe > 15
    assert pressed_patch.mean() > 0.8  # nearly the whole pad
    rows = np.flatnonzero(pressed_stripe.any(axis=1))
    assert 2 <= len(rows) <= 6 and pressed_stripe[rows].all(axis=1).sum() >= 2  # whole rows, a few of them
    point = _press("cylinder", se3.from_euler6([-math.pi / 2, 0, 0, 0, 0, 0])[:3, :3], 0.035,
                   TactileParams(contact="point"))
    assert (point > 15).sum() < pressed_stripe.sum()  # pybullet's points alone: a few dots
