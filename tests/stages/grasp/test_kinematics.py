import numpy as np

from stages.common import se3
from stages.common.bullet import pybullet
from stages.grasp.kinematics import LINKS, HandKinematics
from stages.grasp.objects import grasp_object
from stages.grasp.world import GraspWorld


def test_link_poses_from_recorded_joints_match_the_simulated_hand():
    with GraspWorld(grasp_object("box")) as world, HandKinematics() as kinematics:
        world.place_hand(se3.from_euler6([0.3, -0.2, 1.0, 0.5, 0.1, 0.6]))
        world.preshape(1.0, -0.7, 0.4)
        world.step(0.05)
        links = {pybullet.getJointInfo(world.hand, j, physicsClientId=world.client)[12].decode(): j
                 for j in range(pybullet.getNumJoints(world.hand, physicsClientId=world.client))}
        expected = []
        for link in LINKS:
            state = pybullet.getLinkState(world.hand, links[link], computeForwardKinematics=True,
                                          physicsClientId=world.client)
            expected.append(se3.from_pos_quat(np.array(state[4]), np.array(state[5])))
        found = kinematics.link_poses(world.hand_pose(), world.joint_angles())
    # finger 3 turns with finger 1 by the 7th joint; in the simulation it lags by a few µrad
    np.testing.assert_allclose(found, np.stack(expected), atol=1e-5)
