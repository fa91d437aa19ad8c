"""The three-finger hand: a Schunk-SDH-like kinematic description, written out as URDF.

Frames: the hand frame H has its z axis along the approach direction (the fingers point along +z
when straight) and its origin at the centre of the palm's face. The thumb (finger 2) sits on −x;
fingers 1 and 3 sit on +x at ±y and turn together about their own z axes by the 7th joint,
`rotation` (the SDH's axis 0), in opposite senses: at 0° both close towards the thumb (the
*parallel* preshape), at 60° the three close towards the palm's centre (the *ball* preshape) and
at 90° fingers 1 and 3 face each other. Each finger has a proximal and a distal joint about its
own y axis: 0° is straight, positive flexes the finger towards its closing direction, negative
opens it. Each segment carries a tactile pad on its inner face (the side it closes with):
proximal 14 × 6 and distal 13 × 6 texels.

Dimensions are the SDH's: segments 86.5 mm and 68.5 mm, fingers 66 mm apart across the palm.
`datasets/hands/sdh.urdf` is this module's output (`write_urdf`); a test keeps them the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from stages.grasp.tactile import DISTAL, PROXIMAL, PadShape

URDF_PATH = Path(__file__).resolve().parents[2] / "datasets" / "hands" / "sdh.urdf"

PALM_RADIUS = 0.048  # m
PALM_DEPTH = 0.09
FINGER_BASE_RADIUS = 0.038  # m: finger bases on a circle of this radius on the palm's face
PROXIMAL_LENGTH = 0.0865
DISTAL_LENGTH = 0.0685
SEGMENT_WIDTH = 0.022  # across the finger
SEGMENT_THICKNESS = 0.02  # in the closing direction
FINGERS = ("finger1", "finger2", "finger3")
ROTATION = "rotation"
# The 7 joints in the SDH's order: the rotation, then proximal and distal of each finger.
JOINTS = (ROTATION, "finger1_proximal", "finger1_distal", "finger2_proximal", "finger2_distal",
          "finger3_proximal", "finger3_distal")
JOINT_LIMITS = {ROTATION: (0.0, math.pi / 2), "proximal": (-math.pi / 2, math.pi / 2),
                "distal": (-math.pi / 2, math.pi / 2)}
MAX_TORQUE = 1.4  # N·m at a finger joint, as the SDH's
MAX_SPEED = 1.0  # rad/s


@dataclass(frozen=True)
class Pad:
    """A tactile pad: which segment (link) carries it, its texel array, and where it starts along
    the segment (m from the joint): proximal pads in the middle of their segment, distal ones
    reaching to the fingertip, as on the SDH."""

    name: str  # e.g. "finger1_proximal"
    shape: PadShape
    start: float
    segment_length: float  # m, the segment's inner face from the joint

    @property
    def link(self) -> str:
        return f"{self.name}_link"


PADS = tuple(Pad(f"{finger}_{segment}", shape, start, length) for finger in FINGERS
             for segment, shape, start, length in (
                 ("proximal", PROXIMAL, (PROXIMAL_LENGTH - PROXIMAL.size[0]) / 2, PROXIMAL_LENGTH),
                 ("distal", DISTAL, DISTAL_LENGTH - DISTAL.size[0] - 0.002, DISTAL_LENGTH)))


def finger_bases() -> dict[str, tuple[float, float, float]]:
    """Per finger, its base on the palm's face (x, y) and the yaw of its closing direction at
    rotation 0 (rad)."""
    half_gap = 0.033
    x = math.sqrt(FINGER_BASE_RADIUS**2 - half_gap**2)
    return {"finger1": (x, half_gap, math.pi), "finger2": (-FINGER_BASE_RADIUS, 0.0, 0.0),
            "finger3": (x, -half_gap, math.pi)}


def urdf() -> str:
    """The hand's URDF: the palm as base link, a turning base for fingers 1 and 3, two segments each."""
    parts = ['<?xml version="1.0"?>', '<robot name="sdh">',
             _link("palm", 1.2, _cylinder(PALM_RADIUS, PALM_DEPTH), f"0 0 {-PALM_DEPTH / 2:.5f}")]
    for finger, (x, y, yaw) in finger_bases().items():
        base = f"{finger}_base"
        parts.append(_link(base, 0.05, _box(0.02, 0.02, 0.01), "0 0 0.005"))
        if finger == "finger2":
            parts.append(_joint(f"{finger}_mount", "fixed", "palm", base, f"{x:.5f} {y:.5f} 0", f"0 0 {yaw:.6f}"))
        else:
            axis = "0 0 1" if finger == "finger1" else "0 0 -1"  # they turn in opposite senses
            parts.append(_joint(f"{finger}_rotation", "revolute", "palm", base, f"{x:.5f} {y:.5f} 0",
                                f"0 0 {yaw:.6f}", axis, JOINT_LIMITS[ROTATION]))
        parent, offset = base, 0.01
        for segment, length in (("proximal", PROXIMAL_LENGTH), ("distal", DISTAL_LENGTH)):
            link = f"{finger}_{segment}_link"
            parts.append(_link(link, 0.08, _box(SEGMENT_THICKNESS, SEGMENT_WIDTH, length), f"0 0 {length / 2:.5f}"))
            parts.append(_joint(f"{finger}_{segment}", "revolute", parent, link, f"0 0 {offset:.5f}", "0 0 0",
                                "0 1 0", JOINT_LIMITS[segment]))
            parent, offset = link, length
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_urdf(path: Path = URDF_PATH) -> Path:
    """Write the URDF (the project keeps it at `datasets/hands/sdh.urdf`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf())
    return path


def _link(name: str, mass: float, geometry: str, xyz: str) -> str:
    inertia = f'<inertia ixx="{mass * 1e-4:.6g}" iyy="{mass * 1e-4:.6g}" izz="{mass * 1e-4:.6g}" ixy="0" ixz="0" iyz="0"/>'
    origin = f'<origin xyz="{xyz}" rpy="0 0 0"/>'
    return (f'  <link name="{name}">\n    <inertial>{origin}<mass value="{mass}"/>{inertia}</inertial>\n'
            f'    <visual>{origin}<geometry>{geometry}</geometry></visual>\n'
            f'    <collision>{origin}<geometry>{geometry}</geometry></collision>\n  </link>')


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, rpy: str, axis: str | None = None,
           limits: tuple[float, float] | None = None) -> str:
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/><child link="{child}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>')
    if axis is not None:
        text += f'\n    <axis xyz="{axis}"/>'
    if limits is not None:
        text += (f'\n    <limit lower="{limits[0]:.6f}" upper="{limits[1]:.6f}" effort="{MAX_TORQUE}" '
                 f'velocity="{MAX_SPEED}"/>')
    return text + "\n  </joint>"


def _box(x: float, y: float, z: float) -> str:
    return f'<box size="{x:.5f} {y:.5f} {z:.5f}"/>'


def _cylinder(radius: float, length: float) -> str:
    return f'<cylinder radius="{radius:.5f}" length="{length:.5f}"/>'
