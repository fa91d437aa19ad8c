"""Where the hand's links are, given the palm's pose and the seven joint angles.

A recording holds only the palm pose and the joints (what the robot reports); views and
feature code that need the segments' poses get them here, from the same URDF the grasp world
simulates, by pybullet's forward kinematics in a scene of their own (nothing is stepped).
"""

from __future__ import annotations

import numpy as np

from stages.common import se3
from stages.common.bullet import pybullet
from stages.grasp import hand

LINKS = tuple(f"{finger}_{segment}_link" for finger in hand.FINGERS for segment in ("proximal", "distal"))
"""The finger segments, in the order `link_poses` returns them."""


class HandKinematics:
    """The hand's URDF loaded into a pybullet DIRECT scene of its own, for forward kinematics."""

    def __init__(self):
        self.client = pybullet.connect(pybullet.DIRECT)
        self._p = dict(physicsClientId=self.client)
        self.hand = pybullet.loadURDF(str(hand.URDF_PATH), **self._p)
        count = pybullet.getNumJoints(self.hand, **self._p)
        infos = [pybullet.getJointInfo(self.hand, j, **self._p) for j in range(count)]
        self._joints = {info[1].decode(): info[0] for info in infos}
        self._links = [next(info[0] for info in infos if info[12].decode() == link) for link in LINKS]

    def close(self) -> None:
        pybullet.disconnect(**self._p)

    def __enter__(self) -> HandKinematics:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def link_poses(self, T_world_hand: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """(len(LINKS), 4, 4) world poses of the segments' frames (at their joints), for joints in
        `hand.JOINTS` order."""
        position, quat = se3.to_pos_quat(T_world_hand)
        pybullet.resetBasePositionAndOrientation(self.hand, position.tolist(), quat.tolist(), **self._p)
        angles = dict(zip(hand.JOINTS, np.asarray(joints, dtype=float)))
        rotation = angles.pop(hand.ROTATION)
        angles.update({"finger1_rotation": rotation, "finger3_rotation": rotation})
        for name, angle in angles.items():
            pybullet.resetJointState(self.hand, self._joints[name], float(angle), **self._p)
        states = pybullet.getLinkStates(self.hand, self._links, computeForwardKinematics=True, **self._p)
        return np.stack([se3.from_pos_quat(np.array(s[4]), np.array(s[5])) for s in states])
