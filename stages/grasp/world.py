"""The grasp world: a pybullet scene with a table, one object and the three-finger hand on a wrist.

It stands in for the robot of the TRO and ICRA papers. The wrist is free-floating: a strong fixed
constraint holds the palm at a commanded pose, so the hand can be placed, lifted, carried and
turned. The fingers close as the SDH's do: every finger joint at a constant velocity under a
torque limit, until the hand is static (no tactile change) or fully closed. The tactile pads read
the normal force pybullet reports on the segments' inner faces, shared among the texels by the
compliant layer of `pad_layer`, through the sensor model of `tactile`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.ranges import Friction, NonNegative, Positive, PositiveInt

from stages.common import se3
from stages.common.bodies import object_shapes
from stages.common.bullet import pybullet
from stages.grasp import hand
from stages.grasp.pad_layer import face_grid, layer_forces
from stages.grasp.tactile import TactileParams, ideal_image, reading, texel_response, touched
from stages.push.objects import ObjectModel

PHYSICS_HZ = 240
OBJECT_GROUP = 64  # the object's collision filter group, a bit no other body has: the pads' rays see only it
RAY_START = 0.003  # m behind a pad's face, so that a ray starts outside an object pressed slightly into it


@dataclass(frozen=True)
class GraspWorldParams:
    """Physical parameters of the grasp world (SI units) and how the fingers close."""

    finger_friction: Friction = 0.8  # rubber pads on plastic
    table_friction: Friction = 0.5
    object_friction: Friction = 1.0  # combined with the other body's by product
    object_mass_scale: Positive = 1.0  # the object's true mass, × its model's
    object_com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, object frame: its true centre of mass
    close_speed: Positive = 0.6  # rad/s of every finger joint while closing
    max_torque: Positive = hand.MAX_TORQUE  # N·m
    wrist_force: Positive = 2000.0  # N: how hard the wrist holds its pose
    sample_hz: PositiveInt = 30  # tactile and joint samples per second while closing
    static_seconds: Positive = 0.3  # closed when the readings stay this long ...
    static_tolerance: NonNegative = 30.0  # ... within this many counts of each texel
    static_joint_tolerance: NonNegative = 0.003  # ... and of each joint, rad per sample
    max_close_seconds: Positive = 3.0
    solver_iterations: PositiveInt = 100


@dataclass(frozen=True)
class Sample:
    """One reading while closing: the six pads' images, the seven joint angles, and where the hand
    and the object are."""

    t: float  # s since closing began
    tactile: dict[str, np.ndarray]  # pad name -> (rows, cols) uint16
    joints: np.ndarray  # (7,) rad, in hand.JOINTS order
    T_world_hand: np.ndarray  # 4x4, the palm
    T_world_object: np.ndarray  # 4x4


class GraspWorld:
    """One pybullet DIRECT instance holding the table, an object and the hand.

    Args:
        model: the object.
        params: the world's physics (the object's true mass, friction and centre of mass, which
            a model of it need not know) and closing behaviour.
        tactile: the pads' sensor model.
    """

    def __init__(self, model: ObjectModel, params: GraspWorldParams = GraspWorldParams(),
                 tactile: TactileParams = TactileParams()):
        self.model, self.params, self.tactile_params = model, params, tactile
        self.client = pybullet.connect(pybullet.DIRECT)
        self._p = dict(physicsClientId=self.client)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=1.0 / PHYSICS_HZ, numSolverIterations=params.solver_iterations,
                                           enableConeFriction=1, deterministicOverlappingPairs=1, **self._p)
        pybullet.setGravity(0.0, 0.0, -9.81, **self._p)
        self.table = pybullet.createMultiBody(0.0, pybullet.createCollisionShape(pybullet.GEOM_PLANE, **self._p),
                                              **self._p)
        pybullet.changeDynamics(self.table, -1, lateralFriction=params.table_friction, **self._p)
        collision, _ = object_shapes(self.client, model.parts)
        self.object = pybullet.createMultiBody(model.mass * params.object_mass_scale, collision, -1,
                                               baseInertialFramePosition=list(params.object_com_offset), **self._p)
        pybullet.changeDynamics(self.object, -1, lateralFriction=params.object_friction, spinningFriction=0.002,
                                frictionAnchor=1, **self._p)
        pybullet.setCollisionFilterGroupMask(self.object, -1, OBJECT_GROUP, -1, **self._p)
        inertial = pybullet.getDynamicsInfo(self.object, -1, **self._p)
        self._T_object_inertial = se3.from_pos_quat(np.array(inertial[3]), np.array(inertial[4]))
        self._T_inertial_object = se3.inverse(self._T_object_inertial)
        self.hand = pybullet.loadURDF(str(hand.URDF_PATH), basePosition=[0, 0, 1], **self._p)
        self._joints = {pybullet.getJointInfo(self.hand, j, **self._p)[1].decode(): j
                        for j in range(pybullet.getNumJoints(self.hand, **self._p))}
        self._links = {pybullet.getJointInfo(self.hand, j, **self._p)[12].decode(): j
                       for j in range(pybullet.getNumJoints(self.hand, **self._p))}
        for link in range(-1, pybullet.getNumJoints(self.hand, **self._p)):
            pybullet.changeDynamics(self.hand, link, lateralFriction=params.finger_friction, frictionAnchor=1, **self._p)
        self._wrist = pybullet.createConstraint(self.hand, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                                [0, 0, 1], **self._p)
        self._start = pybullet.saveState(**self._p)
        self._static: int | None = None  # `remember_static`'s state

    def reset(self) -> None:
        """Back to the scene as built: hand open above the table, object as placed, nothing moving,
        no contact remembered; so a grasp does not depend on the grasps before it."""
        pybullet.restoreState(self._start, **self._p)
        self.preshape(0.0, 0.0, 0.0)
        self.hold_hand(self.hand_pose())

    def close(self) -> None:
        pybullet.disconnect(**self._p)

    def __enter__(self) -> GraspWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- placing ---------------------------------------------------------------------------

    def place_object(self, T_world_object: np.ndarray) -> None:
        """Put the object at a pose, at rest."""
        position, quat = se3.to_pos_quat(T_world_object @ self._T_object_inertial)
        pybullet.resetBasePositionAndOrientation(self.object, position.tolist(), quat.tolist(), **self._p)
        pybullet.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0], **self._p)

    def object_pose(self) -> np.ndarray:
        """The object frame's pose in the world, 4x4."""
        position, quat = pybullet.getBasePositionAndOrientation(self.object, **self._p)
        return se3.from_pos_quat(np.array(position), np.array(quat)) @ self._T_inertial_object

    def centre_of_mass(self) -> np.ndarray:
        """(3,) the object's true centre of mass in the world, m."""
        return np.array(pybullet.getBasePositionAndOrientation(self.object, **self._p)[0])

    def hand_touches(self, what: str) -> bool:
        """Whether any part of the hand touches (or overlaps) the object or the table."""
        body = {"object": self.object, "table": self.table}[what]
        return bool(pybullet.getClosestPoints(self.hand, body, 0.0, **self._p))

    def place_hand(self, T_world_hand: np.ndarray) -> None:
        """Put the palm at a pose at once (no motion through the scene) and hold it there."""
        position, quat = se3.to_pos_quat(T_world_hand)
        pybullet.resetBasePositionAndOrientation(self.hand, position.tolist(), quat.tolist(), **self._p)
        pybullet.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0], **self._p)
        self.hold_hand(T_world_hand)

    def hold_hand(self, T_world_hand: np.ndarray) -> None:
        """Command the wrist to a pose; the palm follows over the next steps."""
        position, quat = se3.to_pos_quat(T_world_hand)
        pybullet.changeConstraint(self._wrist, position.tolist(), quat.tolist(), maxForce=self.params.wrist_force,
                                  **self._p)

    def hand_pose(self) -> np.ndarray:
        position, quat = pybullet.getBasePositionAndOrientation(self.hand, **self._p)
        return se3.from_pos_quat(np.array(position), np.array(quat))

    def preshape(self, rotation: float, proximal: float, distal: float) -> None:
        """Set the 7th joint and every finger's proximal and distal joints (rad), and hold them."""
        targets = {"finger1_rotation": rotation, "finger3_rotation": rotation}
        for finger in hand.FINGERS:
            targets[f"{finger}_proximal"], targets[f"{finger}_distal"] = proximal, distal
        for name, angle in targets.items():
            pybullet.resetJointState(self.hand, self._joints[name], angle, 0.0, **self._p)
            pybullet.setJointMotorControl2(self.hand, self._joints[name], pybullet.POSITION_CONTROL,
                                           targetPosition=angle, force=self.params.max_torque, **self._p)

    # --- acting ----------------------------------------------------------------------------

    def step(self, seconds: float) -> None:
        for _ in range(max(1, int(round(seconds * PHYSICS_HZ)))):
            pybullet.stepSimulation(**self._p)

    def push_object(self, force: np.ndarray, seconds: float) -> None:
        """Push the object at its centre of mass with a world-frame force (N) for `seconds`."""
        for _ in range(max(1, int(round(seconds * PHYSICS_HZ)))):
            position = pybullet.getBasePositionAndOrientation(self.object, **self._p)[0]
            pybullet.applyExternalForce(self.object, -1, list(map(float, force)), position, pybullet.WORLD_FRAME,
                                        **self._p)
            pybullet.stepSimulation(**self._p)

    def close_fingers(self, rng: np.random.Generator | None = None) -> list[Sample]:
        """Close every finger joint at constant velocity under the torque limit until pads and
        joints stay still (`static_seconds`) or the fingers reach their limits; the samples from the first
        contact on (the papers' grasp sequence). The fingers keep pressing afterwards."""
        params = self.params
        for finger in hand.FINGERS:
            for segment in ("proximal", "distal"):
                pybullet.setJointMotorControl2(self.hand, self._joints[f"{finger}_{segment}"],
                                               pybullet.VELOCITY_CONTROL, targetVelocity=params.close_speed,
                                               force=params.max_torque, **self._p)
        period = 1.0 / params.sample_hz
        samples: list[Sample] = []
        still = 0.0
        for tick in range(int(params.max_close_seconds * params.sample_hz)):
            self.step(period)
            sample = Sample((tick + 1) * period, self.tactile(rng), self.joint_angles(), self.hand_pose(),
                            self.object_pose())
            touching = any(touched(image, self.tactile_params) for image in sample.tactile.values())
            if samples or touching:
                if samples and self._unchanged(samples[-1], sample):
                    still += period
                else:
                    still = 0.0
                samples.append(sample)
            if still >= params.static_seconds or self._fully_closed():
                break
        return samples

    def _unchanged(self, before: Sample, after: Sample) -> bool:
        """No texel and no joint moved between two samples (by more than the tolerances)."""
        params = self.params
        return bool(np.abs(after.joints - before.joints).max() <= params.static_joint_tolerance and all(
            np.abs(after.tactile[name].astype(float) - before.tactile[name]).max() <= params.static_tolerance
            for name in after.tactile))

    def _fully_closed(self) -> bool:
        upper = hand.JOINT_LIMITS["proximal"][1] - 0.02
        return all(self.joint_angles()[1:] >= upper)

    def remember_static(self) -> None:
        """Keep the scene as it is now, a grasp's static state, for `release`."""
        if self._static is not None:
            pybullet.removeState(self._static, **self._p)
        self._static = pybullet.saveState(**self._p)

    def release(self, retreat: float = 0.1, seconds: float = 0.5) -> None:
        """A rejected grasp, never lifted: back to the static state `remember_static` kept, the
        fingers open where the hand is, the hand draws back `retreat` m along its approach, and the
        object comes to rest wherever that leaves it (moved, tipped or fallen)."""
        if self._static is None:
            raise RuntimeError("release needs a static state kept by remember_static")
        pybullet.restoreState(self._static, **self._p)
        start = self.hand_pose()
        self.hold_hand(start)
        for finger in hand.FINGERS:
            for segment, angle in (("proximal", -0.5), ("distal", 0.0)):
                pybullet.setJointMotorControl2(self.hand, self._joints[f"{finger}_{segment}"], pybullet.POSITION_CONTROL,
                                               targetPosition=angle, maxVelocity=hand.MAX_SPEED,
                                               force=self.params.max_torque, **self._p)
        self.step(seconds)
        ticks = max(1, int(seconds * 60))
        for tick in range(1, ticks + 1):
            back = start.copy()
            back[:3, 3] -= start[:3, 2] * retreat * tick / ticks  # the approach runs along the palm's z
            self.hold_hand(back)
            self.step(1.0 / 60.0)
        self.step(seconds)

    # --- sensing ---------------------------------------------------------------------------

    def joint_angles(self) -> np.ndarray:
        """(7,) the SDH's joint angles, rad: the rotation, then proximal and distal per finger."""
        names = ["finger1_rotation", *hand.JOINTS[1:]]
        return np.array([pybullet.getJointState(self.hand, self._joints[name], **self._p)[0] for name in names])

    def tactile(self, rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
        """Every pad's reading now: the normal force on its segment's inner face, on the texels the
        layer shares it among (`contact="area"`) or at pybullet's contact points (`"point"`)."""
        params = self.tactile_params
        frames, presses = {}, {}
        for pad in hand.PADS:
            link = self._links[pad.link]
            contacts = pybullet.getContactPoints(self.hand, self.object, link, -1, **self._p)
            state = pybullet.getLinkState(self.hand, link, computeForwardKinematics=True, **self._p)
            frames[pad.name] = se3.from_pos_quat(np.array(state[4]), np.array(state[5]))
            presses[pad.name] = _face_contacts(pad, frames[pad.name], contacts)
        if params.contact == "point":
            ideal = {pad.name: ideal_image(pad.shape, *_near_texels(pad, *presses[pad.name], params), params)
                     for pad in hand.PADS}
        else:
            ideal = {pad.name: np.zeros((pad.shape.rows, pad.shape.cols)) for pad in hand.PADS}
            pressed = [pad for pad in hand.PADS if presses[pad.name][1].sum() > 0.0]
            for pad, gaps in zip(pressed, self._layer_gaps(pressed, frames)):
                _, on_pad = face_grid(pad)
                forces = layer_forces(gaps, float(presses[pad.name][1].sum()), params.layer_stiffness,
                                      pad.shape.pitch**2)
                ideal[pad.name] = (texel_response(pad.shape, params) @ forces[on_pad]).reshape(ideal[pad.name].shape)
        return {pad.name: reading(ideal[pad.name], params, rng) for pad in hand.PADS}

    def _layer_gaps(self, pads: list[hand.Pad], frames: dict[str, np.ndarray]) -> list[np.ndarray]:
        """Per pad, the object's surface above each point of its segment's `face_grid` along the
        pad's normal, m, from the deepest point (inf beyond the layer's thickness): one batch of
        rays that see only the object."""
        if not pads:
            return []
        face = hand.SEGMENT_THICKNESS / 2.0
        reach = RAY_START + self.tactile_params.layer_thickness
        starts, ends = [], []
        for pad in pads:
            points, _ = face_grid(pad)
            local = np.column_stack([np.full(len(points), face - RAY_START),
                                     points[:, 1] - pad.shape.size[1] / 2.0, points[:, 0] + pad.start])
            starts.append(se3.transform_points(frames[pad.name], local))
            local[:, 0] += reach
            ends.append(se3.transform_points(frames[pad.name], local))
        hits = pybullet.rayTestBatch(np.concatenate(starts).tolist(), np.concatenate(ends).tolist(),
                                     collisionFilterMask=OBJECT_GROUP, **self._p)
        height = np.array([h[2] * reach - RAY_START if h[0] == self.object else np.inf for h in hits])
        gaps = np.split(height, np.cumsum([len(s) for s in starts])[:-1])
        return [g - g.min() if np.isfinite(g).any() else g for g in gaps]

    def contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All hand–object contacts: points (K, 3), unit normals into the object (K, 3), and
        normal forces (K,) N; for the grasp qualities."""
        found = pybullet.getContactPoints(self.hand, self.object, **self._p)
        if not found:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        points = np.array([c[6] for c in found])  # on the object
        normals = -np.array([c[7] for c in found])  # pybullet's normal points from the object to the hand
        return points, normals, np.array([c[9] for c in found])


def _face_contacts(pad: hand.Pad, T_world_link: np.ndarray, contacts) -> tuple[np.ndarray, np.ndarray]:
    """The contacts on `pad`'s segment's inner face as pad coordinates (K, 2: along the rows, across
    the columns, m) and their pressing forces (K,), N."""
    if not contacts:
        return np.zeros((0, 2)), np.zeros(0)
    on_hand = np.array([c[5] for c in contacts])
    local = se3.transform_points(se3.inverse(T_world_link), on_hand)
    outward = T_world_link[:3, 0]  # the segment's inner face looks along its +x
    towards_hand = np.array([c[7] for c in contacts])  # pybullet's normal: from the object to the hand
    pressing = np.array([c[9] for c in contacts]) * np.clip(-(towards_hand @ outward), 0.0, None)
    on_face = np.abs(local[:, 0] - hand.SEGMENT_THICKNESS / 2.0) < 0.003
    points = np.column_stack([local[:, 2] - pad.start, local[:, 1] + pad.shape.size[1] / 2.0])
    return points[on_face], pressing[on_face]


def _near_texels(pad: hand.Pad, points: np.ndarray, forces: np.ndarray,
                 params: TactileParams) -> tuple[np.ndarray, np.ndarray]:
    """The point contacts on the texels or near enough to deform the pad's rim (Eq. 12's footprint)."""
    reach = 1e-3 * np.sqrt(max(params.alpha / params.beta - 1.0, 0.0))
    length, width = pad.shape.size
    inside = ((points[:, 0] >= -reach) & (points[:, 0] <= length + reach) & (points[:, 1] >= -reach)
              & (points[:, 1] <= width + reach))
    return points[inside], forces[inside]
