import math

import numpy as np

from stages.common.bullet import pybullet
from stages.grasp.hand import JOINTS, PADS, URDF_PATH, urdf


def test_the_shipped_urdf_is_the_modules_output():
    assert URDF_PATH.read_text() == urdf()


def test_the_hand_loads_with_its_seven_joints_and_six_padded_segments():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        hand = pybullet.loadURDF(str(URDF_PATH), useFixedBase=True, physicsClientId=client)
        infos = [pybullet.getJointInfo(hand, j, physicsClientId=client) for j in range(
            pybullet.getNumJoints(hand, physicsClientId=client))]
        movable = {info[1].decode() for info in infos if info[2] == pybullet.JOINT_REVOLUTE}
        assert movable == set(JOINTS[1:]) | {"finger1_rotation", "finger3_rotation"}  # the 7th drives two
        links = {info[12].decode() for info in infos}
        assert {pad.link for pad in PADS} <= links and len(PADS) == 6
        # Straight fingers point along the approach axis: the distal tips lie above the palm.
        for j, info in enumerate(infos):
            if info[1].decode().endswith("distal"):
                state = pybullet.getLinkState(hand, j, physicsClientId=client)
                assert state[4][2] > 0.08
        # At rotation 0 fingers 1 and 3 close towards the thumb (-x): flexing moves their tips to -x.
        index = {info[1].decode(): j for j, info in enumerate(infos)}
        pybullet.resetJointState(hand, index["finger1_proximal"], math.radians(45), physicsClientId=client)
        tip = pybullet.getLinkState(hand, index["finger1_distal"], physicsClientId=client)[4]
        assert tip[0] < 0.0 and np.isclose(tip[1], 0.033, atol=1e-6)
    finally:
        pybullet.disconnect(client)
