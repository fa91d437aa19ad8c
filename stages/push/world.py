"""The push world: a pybullet scene with a table, one object, a position-controlled finger, and
optionally a camera and a virtual occluder.

It stands in for the real robot. Its physical parameters (friction that varies over the table,
centre-of-mass offset, restitution) are the world's own; learned models never read them, they
see only the observed poses that `simulate` records.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from typing import Annotated
from pathlib import Path

import numpy as np

from schemas.ranges import Fraction, Friction, Range

from stages.common import se3
from stages.common.bodies import object_shapes
from stages.common.bullet import pybullet
from stages.push import textures
from stages.push.camera import Camera, CameraParams
from stages.push.objects import ObjectModel

PHYSICS_HZ = 240  # fine enough for stable tipping and toppling with 150 solver iterations
FINGER_ROD_LENGTH = 0.15
PARKED = np.array([0.0, 0.0, 1.0])  # where the finger waits while an object settles


@dataclass(frozen=True)
class WorldParams:
    """Physical parameters of the world (SI units); defaults give a plausible wooden table.

    Like a real robot's world, the defaults hold effects a nominal model does not know: friction
    that varies over the table by ±30 % and a centre of mass 1 cm off the geometric centre.
    """

    ground_friction: Friction = 0.45
    # relative amplitude of the friction field over the table
    ground_friction_variation: Annotated[float, Range(ge=0, lt=1)] = 0.3
    finger_friction: Friction = 0.3
    spinning_friction: Friction = 0.001
    rolling_friction: Friction = 0.0
    restitution: Fraction = 0.0
    mass_scale: Annotated[float, Range(gt=0, le=1000)] = 1.0
    com_offset: tuple[float, float, float] = (0.008, 0.006, 0.0)  # m, object frame: mass from the solid's centre
    finger_radius: Annotated[float, Range(gt=0, le=0.1)] = 0.01  # m: a wider tip is a paddle, not a finger
    finger_max_force: Annotated[float, Range(gt=0, le=10_000)] = 200.0  # N: the arm is position-controlled and strong
    solver_iterations: Annotated[int, Range(ge=1, le=10000)] = 150


class PushWorld:
    """One pybullet DIRECT instance holding the table, an object, the finger and maybe a camera.

    A fresh instance per batch keeps runs deterministic whatever process or order runs them.
    """

    def __init__(self, model: ObjectModel, params: WorldParams, friction_seed: int = 0,
                 camera: CameraParams | None = None):
        self.model, self.params = model, params
        self.client = pybullet.connect(pybullet.DIRECT)
        self._p = dict(physicsClientId=self.client)
        self._textures = tempfile.TemporaryDirectory(prefix="dexter-textures-")
        pybullet.resetSimulation(**self._p)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=1.0 / PHYSICS_HZ, numSolverIterations=params.solver_iterations,
                                           enableConeFriction=1, deterministicOverlappingPairs=1, **self._p)
        pybullet.setGravity(0.0, 0.0, -9.81, **self._p)
        self.camera = Camera(camera, self.client) if camera is not None and camera.enabled else None
        self.ground = self._make_ground()
        if self.camera is not None:  # the table alone is in the scene: that is the background
            self.camera.freeze_background([self.ground])
        self.object = self._make_object()
        inertial = pybullet.getDynamicsInfo(self.object, -1, **self._p)
        self._T_object_inertial = se3.from_pos_quat(np.array(inertial[3]), np.array(inertial[4]))
        self._inertial_to_object = pybullet.invertTransform(inertial[3], inertial[4])
        self.finger, self._finger_constraint = self._make_finger()
        self.occluder = self._make_occluder(camera) if self.camera is not None and camera.occluder else None
        self._friction_phases = np.random.default_rng(friction_seed).uniform(0.0, 2.0 * math.pi, size=4)

    def close(self) -> None:
        """Disconnect the physics client and remove the texture files."""
        pybullet.disconnect(**self._p)
        self._textures.cleanup()

    def __enter__(self) -> PushWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _texture(self, name: str, image: np.ndarray) -> int:
        path = textures.write_png(image, Path(self._textures.name) / f"{name}.png")
        return pybullet.loadTexture(str(path), **self._p)

    def _make_ground(self) -> int:
        shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, **self._p)
        visual = -1
        if self.camera is not None:
            visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=[1.0, 1.0, 0.001],
                                                visualFramePosition=[0, 0, -0.001], **self._p)
        ground = pybullet.createMultiBody(0.0, shape, visual, **self._p)
        pybullet.changeDynamics(ground, -1, lateralFriction=self.params.ground_friction,
                                restitution=self.params.restitution, **self._p)
        if self.camera is not None:
            pybullet.changeVisualShape(ground, -1, textureUniqueId=self._texture("table", textures.table_texture()),
                                       rgbaColor=[1, 1, 1, 1], **self._p)
        return ground

    def _make_object(self) -> int:
        if self.model.urdf is not None:
            body = pybullet.loadURDF(self.model.urdf, **self._p)
        else:
            collision, visual = object_shapes(self.client, self.model.parts, visual=self.camera is not None)
            body = pybullet.createMultiBody(self.model.mass * self.params.mass_scale, collision, visual,
                                            baseInertialFramePosition=list(self.model.centre_of_mass()
                                                                           + self.params.com_offset), **self._p)
            if self.camera is not None:
                texture = self._texture("object", textures.object_texture(self.model.color))
                pybullet.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], **self._p)
        pybullet.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=self.params.spinning_friction,
                                rollingFriction=self.params.rolling_friction, restitution=self.params.restitution,
                                **self._p)
        return body

    def _make_finger(self) -> tuple[int, int]:
        radius = self.params.finger_radius
        # A sphere tip with a thinner rod rising from it, as on the arm's rigid finger.
        arguments = dict(shapeTypes=[pybullet.GEOM_SPHERE, pybullet.GEOM_CYLINDER], radii=[radius, 0.6 * radius],
                         lengths=[0.0, FINGER_ROD_LENGTH], halfExtents=[[0, 0, 0], [0, 0, 0]])
        frames = [[0, 0, 0], [0, 0, radius + FINGER_ROD_LENGTH / 2]]
        shape = pybullet.createCollisionShapeArray(**arguments, collisionFramePositions=frames, **self._p)
        visual = -1
        if self.camera is not None:
            visual = pybullet.createVisualShapeArray(**arguments, visualFramePositions=frames,
                                                     rgbaColors=[[0.6, 0.6, 0.65, 1]] * 2, **self._p)
        finger = pybullet.createMultiBody(0.2, shape, visual, basePosition=PARKED.tolist(), **self._p)
        pybullet.changeDynamics(finger, -1, lateralFriction=self.params.finger_friction, **self._p)
        constraint = pybullet.createConstraint(finger, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                               PARKED.tolist(), **self._p)
        return finger, constraint

    def _make_occluder(self, camera: CameraParams) -> int:
        """A visual-only panel (no collision) that hides part of the object from the camera."""
        width, height = camera.occluder_size
        visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=[width / 2, 0.002, height / 2], **self._p)
        body = pybullet.createMultiBody(0.0, -1, visual, basePosition=[0, 0, -1], **self._p)
        texture = self._texture("occluder", textures.occluder_texture(camera.occluder_texture))
        pybullet.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], **self._p)
        return body

    def place_occluder(self, object_position: np.ndarray | None) -> None:
        """Stand the occluder on the line from the object towards the camera, facing the camera;
        None: out of the scene."""
        if object_position is None:
            pybullet.resetBasePositionAndOrientation(self.occluder, [0, 0, -1], [0, 0, 0, 1], **self._p)
            return
        eye = self.camera.T_world_camera[:3, 3]
        along = self.camera.params.occluder_placement
        position = object_position + along * (eye - object_position)
        position[2] = self.camera.params.occluder_size[1] / 2.0
        yaw = math.atan2(eye[1] - object_position[1], eye[0] - object_position[0]) + math.pi / 2.0
        quat = pybullet.getQuaternionFromEuler([0.0, 0.0, yaw])
        pybullet.resetBasePositionAndOrientation(self.occluder, position.tolist(), quat, **self._p)

    def ground_friction_at(self, x: float, y: float) -> float:
        """The friction coefficient of the table at (x, y): a smooth seeded field around the mean."""
        a = self._friction_phases
        wave = 0.5 * (math.sin(6.0 * x + a[0]) * math.cos(5.0 * y + a[1]) + math.sin(4.0 * (x + y) + a[2]))
        return self.params.ground_friction * (1.0 + self.params.ground_friction_variation * wave)

    def place_object(self, T_world_object: np.ndarray) -> None:
        """Put the object at a pose with no velocity."""
        position, quat = se3.to_pos_quat(T_world_object @ self._T_object_inertial)
        pybullet.resetBasePositionAndOrientation(self.object, position.tolist(), quat.tolist(), **self._p)
        pybullet.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0], **self._p)

    def place_finger(self, position: np.ndarray) -> None:
        """Put the finger at a position, at rest, and hold it there."""
        pybullet.resetBasePositionAndOrientation(self.finger, list(map(float, position)), [0, 0, 0, 1], **self._p)
        pybullet.resetBaseVelocity(self.finger, [0, 0, 0], [0, 0, 0], **self._p)
        self.move_finger(position)

    def settle(self, seconds: float = 2.0, speed: float = 1e-3) -> None:
        """Let the object come to rest (finger parked), up to `seconds` of simulated time."""
        self.place_finger(PARKED)
        for _ in range(int(seconds * PHYSICS_HZ / 16)):
            self.step(16)
            linear, angular = pybullet.getBaseVelocity(self.object, **self._p)
            if np.linalg.norm(linear) < speed and np.linalg.norm(angular) < 10 * speed:
                break

    def move_finger(self, target: np.ndarray) -> None:
        """Command the finger's position for the next physics steps."""
        pybullet.changeConstraint(self._finger_constraint, list(map(float, target)),
                                  maxForce=self.params.finger_max_force, **self._p)

    def step(self, substeps: int) -> None:
        """Advance physics by `substeps` steps of 1/PHYSICS_HZ s.

        The table's friction under the object is updated once per call (a sample or camera tick,
        during which the object moves millimetres while the field varies over centimetres).
        """
        x, y, _ = pybullet.getBasePositionAndOrientation(self.object, **self._p)[0]
        pybullet.changeDynamics(self.ground, -1, lateralFriction=self.ground_friction_at(x, y), **self._p)
        for _ in range(substeps):
            pybullet.stepSimulation(**self._p)

    def object_pos_quat(self) -> tuple[np.ndarray, np.ndarray]:
        """The exact pose of the object frame in the world: position (m) and quaternion xyzw.

        pybullet reports the pose of the inertial frame, which a centre-of-mass offset (or a URDF's
        inertial origin) moves away from the object frame; this undoes that offset.
        """
        position, quat = pybullet.getBasePositionAndOrientation(self.object, **self._p)
        position, quat = pybullet.multiplyTransforms(position, quat, *self._inertial_to_object)
        return np.array(position), np.array(quat)

    def object_pose(self) -> np.ndarray:
        """The exact pose of the object frame in the world, 4x4."""
        return se3.from_pos_quat(*self.object_pos_quat())

    def finger_position(self) -> np.ndarray:
        """Where the finger tip centre actually is (it lags its command slightly under load)."""
        return np.array(pybullet.getBasePositionAndOrientation(self.finger, **self._p)[0])

    def finger_object_distance(self, max_distance: float = 0.5) -> float:
        """Closest distance between finger and object surfaces (negative when penetrating)."""
        points = pybullet.getClosestPoints(self.finger, self.object, max_distance, **self._p)
        return min((p[8] for p in points), default=max_distance)

    def in_contact(self) -> bool:
        """True when finger and object touch."""
        return len(pybullet.getContactPoints(self.finger, self.object, **self._p)) > 0
