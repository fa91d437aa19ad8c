"""pybullet shapes of the project's object models, shared by the push and the grasp worlds."""

from __future__ import annotations

from stages.common import se3
from stages.common.bullet import pybullet


def object_shapes(client: int, parts, visual: bool = False) -> tuple[int, int]:
    """Collision and (if `visual`) visual shape ids of an object model's parts: boxes and z-axis
    cylinders as a compound shape, a single mesh as its convex hull, in the object frame; -1 for
    no visual shape."""
    p = dict(physicsClientId=client)
    if parts[0].shape == "mesh":  # one mesh (the model has no other part): its convex hull
        if len(parts) > 1:
            raise ValueError("a mesh part cannot be combined with other parts in one body")
        vertices = se3.transform_points(parts[0].T_object_part, parts[0].vertices).tolist()
        collision = pybullet.createCollisionShape(pybullet.GEOM_MESH, vertices=vertices, **p)
        shown = pybullet.createVisualShape(pybullet.GEOM_MESH, vertices=vertices,
                                           indices=parts[0].faces.ravel().tolist(), **p) if visual else -1
        return collision, shown
    arguments = dict(
        shapeTypes=[pybullet.GEOM_BOX if part.shape == "box" else pybullet.GEOM_CYLINDER for part in parts],
        halfExtents=[list(part.size) if part.shape == "box" else [0, 0, 0] for part in parts],
        radii=[part.size[0] if part.shape == "cylinder" else 0.0 for part in parts],
        lengths=[2 * part.size[1] if part.shape == "cylinder" else 0.0 for part in parts],
    )
    poses = [se3.to_pos_quat(part.T_object_part) for part in parts]
    positions, orientations = [q[0].tolist() for q in poses], [q[1].tolist() for q in poses]
    collision = pybullet.createCollisionShapeArray(**arguments, collisionFramePositions=positions,
                                                   collisionFrameOrientations=orientations, **p)
    shown = pybullet.createVisualShapeArray(**arguments, visualFramePositions=positions,
                                            visualFrameOrientations=orientations, **p) if visual else -1
    return collision, shown

