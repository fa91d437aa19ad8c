"""The robot's physical test of a grasp (ICRA paper, Section II): how far it holds up.

After the fingers have closed, the hand lifts the object, carries it, turns it by ±120° about the
approach direction and has it pushed, as the papers' robot did. The grasp's *level* is the last of
reached / lifted / transported / rotated / pushed it survived; a stage fails when the object drops
or moves in the hand by more than the stated bound. *Stable* means at least rotated (the TRO
paper's label), or at least `stable_level` (the IROS paper's robot only lifted: `lifted`). Motions are smooth (cosine ramps), slow enough to be quasi-static.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.ranges import NonNegative, Positive

from stages.common import se3
from stages.grasp.world import GraspWorld

LEVELS = ("none", "reached", "lifted", "transported", "rotated", "pushed")


@dataclass(frozen=True)
class ShakeParams:
    """The physical test's motions and what counts as the object moving in the hand."""

    lift: NonNegative = 0.10  # m up
    transport: NonNegative = 0.20  # m sideways
    turn_deg: float = 120.0  # about the approach axis, each way
    push_force: NonNegative = 2.0  # N on the object, along each of the hand's two cross axes in turn
    stage_seconds: Positive = 1.0
    slip_translation: Positive = 0.01  # m of the object in the hand frame
    slip_rotation_deg: Positive = 10.0
    stable_level: str = "rotated"  # the least level a stable grasp passes


@dataclass(frozen=True)
class GraspOutcome:
    level: str  # the last stage passed
    stable: bool
    slip_translation: float  # m, largest motion of the object in the hand while it was held
    slip_rotation_deg: float


def physical_test(world: GraspWorld, params: ShakeParams = ShakeParams()) -> GraspOutcome:
    """Run the test on the grasp the world holds now (fingers closed and pressing)."""
    points, _, _ = world.contacts()
    if len(points) == 0:
        return GraspOutcome("none", False, math.inf, math.inf)
    start = world.hand_pose()
    held = se3.relative(start, world.object_pose())
    worst = [0.0, 0.0]

    def still_held() -> bool:
        moved = se3.relative(held, se3.relative(world.hand_pose(), world.object_pose()))
        worst[0] = max(worst[0], float(np.linalg.norm(moved[:3, 3])))
        worst[1] = max(worst[1], float(np.degrees(se3.rotation_angle(moved))))
        return worst[0] <= params.slip_translation and worst[1] <= params.slip_rotation_deg

    def move(target_of, seconds: float) -> bool:
        ticks = max(1, int(seconds * 60))
        for tick in range(1, ticks + 1):
            share = 0.5 - 0.5 * math.cos(math.pi * tick / ticks)
            world.hold_hand(target_of(share))
            world.step(1.0 / 60.0)
            if not still_held():
                return False
        return True

    level = "reached"
    lifted = se3.from_euler6([0, 0, 0, 0, 0, params.lift]) @ start
    carried = se3.from_euler6([0, 0, 0, params.transport, 0, 0]) @ lifted
    turn = math.radians(params.turn_deg)
    stages = [
        ("lifted", lambda s: se3.from_euler6([0, 0, 0, 0, 0, s * params.lift]) @ start, 1.0),
        ("transported", lambda s: se3.from_euler6([0, 0, 0, s * params.transport, 0, 0]) @ lifted, 1.5),
    ]
    for name, target_of, scale in stages:
        if not move(target_of, scale * params.stage_seconds):
            return _result(level, worst, params)
        level = name
    current = 0.0
    for angle in (turn, -turn, 0.0):  # +120°, through to −120°, back
        if not move(lambda s, a=angle, c=current: carried @ se3.from_euler6([0, 0, c + s * (a - c), 0, 0, 0]),
                    params.stage_seconds * abs(angle - current) / turn):
            return _result(level, worst, params)
        current = angle
    level = "rotated"
    for axis in (0, 1):
        direction = carried[:3, axis] * params.push_force
        for _ in range(int(params.stage_seconds * 60)):
            world.push_object(direction, 1.0 / 60.0)
            if not still_held():
                return _result(level, worst, params)
    return _result("pushed", worst, params)


def _result(level: str, worst: list[float], params: ShakeParams) -> GraspOutcome:
    return GraspOutcome(level, LEVELS.index(level) >= LEVELS.index(params.stable_level), worst[0], worst[1])
