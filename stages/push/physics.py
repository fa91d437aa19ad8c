"""The physics baseline (the paper's PhysX row): a separate simulator with nominal parameters.

It is built from what a user would know: the object's mesh and nominal mass, the centre of mass at
the mesh's geometric centre, uniform friction and the simulator's usual contact settings; none of
the world's own effects (its centre-of-mass offset, the friction that varies over the table, its
spinning friction and restitution, the tracker noise). Friction coefficients, then a mass scale
and a centre-of-mass offset, are estimated by coordinate descent over small grids on the training
pushes only; each test push is then replayed open loop: the object placed at its observed start
pose, the finger moved along the planned path, nothing corrected.
"""

from __future__ import annotations

import itertools

import numpy as np

from stages.common import metrics
from stages.push.objects import ObjectModel
from stages.push.predictor import PushPredictor
from stages.push.simulate import SAMPLE_HZ
from stages.push.trials import PushTrial
from stages.push.world import PHYSICS_HZ, PushWorld, WorldParams
TUNED = ("ground_friction", "finger_friction", "mass_scale", "com_x", "com_y")


class PhysicsPredictor(PushPredictor):
    """Replays pushes in a nominal pybullet world whose parameters are estimated on training pushes.

    Args:
        ground_friction: candidate object–table friction coefficients of the first grid.
        finger_friction: candidate finger–object friction coefficients of the first grid.
        mass_scale: candidate scalings of the nominal mass, searched after the friction.
        com_shift: candidate shifts of the centre of mass along the object's x, then its y axis
            (m), searched last; 0 is the geometric centre.
        tuning_trials: at most this many training trials score each grid point (each costs one
            simulation per trial).
        finger_radius: the finger tip radius, m (the robot's, so known).
        random_state: picks the tuning trials.

    Fitted attributes: `ground_friction_`, `finger_friction_`, `mass_scale_`, `com_offset_` (the
    estimates) and `tuning_scores_` (per grid point tried, in the order tried: its `TUNED` values
    and the mean E_av).
    """

    def __init__(self, ground_friction=(0.3, 0.45, 0.6), finger_friction=(0.2, 0.4), mass_scale=(1.0,),
                 com_shift=(-0.01, 0.0, 0.01), tuning_trials: int = 8, finger_radius: float = 0.01,
                 random_state=0):
        self.ground_friction = ground_friction
        self.finger_friction = finger_friction
        self.mass_scale = mass_scale
        self.com_shift = com_shift
        self.tuning_trials = tuning_trials
        self.finger_radius = finger_radius
        self.random_state = random_state

    def fit(self, trials: list[PushTrial]) -> "PhysicsPredictor":
        """Coordinate descent: the friction pair with the lowest mean E_av at the nominal mass and
        centre, then the mass scale, then the centre's x shift, then its y shift."""
        rng = np.random.default_rng(self.random_state)
        chosen = [trials[i] for i in rng.permutation(len(trials))[: self.tuning_trials]]
        points = chosen[0].model.sample_points(50, rng)
        scores: dict[tuple, float] = {}

        def score(point: tuple) -> float:
            if point not in scores:
                params = self._params(*point)
                scores[point] = float(np.mean([metrics.trajectory_errors(
                    self._replay(t.model, params, t.T_world_object[0], t.planned_finger),
                    t.T_world_object, points)["E_av"] for t in chosen]))
            return scores[point]

        best = min(((g, f, 1.0, 0.0, 0.0) for g, f in itertools.product(self.ground_friction, self.finger_friction)),
                   key=score)
        for axis, candidates in ((2, self.mass_scale), (3, self.com_shift), (4, self.com_shift)):
            best = min((best[:axis] + (value,) + best[axis + 1:] for value in candidates), key=score)
        self.ground_friction_, self.finger_friction_, self.mass_scale_ = best[:3]
        self.com_offset_ = (best[3], best[4], 0.0)
        self.tuning_scores_ = [dict(zip(TUNED, point), E_av=value) for point, value in scores.items()]
        return super().fit(trials)

    def chosen_settings(self) -> dict[str, float]:
        """The estimated friction coefficients, mass scale and centre-of-mass shift (m)."""
        return {"ground_friction": self.ground_friction_, "finger_friction": self.finger_friction_,
                "mass_scale": self.mass_scale_, "com_x": self.com_offset_[0], "com_y": self.com_offset_[1]}

    def _params(self, ground: float, finger: float, mass: float, com_x: float, com_y: float) -> WorldParams:
        """A nominal world: every field set here, so that no default of the world's own leaks in."""
        return WorldParams(ground_friction=ground, ground_friction_variation=0.0, finger_friction=finger,
                           spinning_friction=0.0, rolling_friction=0.0, restitution=0.0, mass_scale=mass,
                           com_offset=(com_x, com_y, 0.0), finger_radius=self.finger_radius,
                           finger_max_force=200.0, solver_iterations=150)

    def predict_trajectory(self, model: ObjectModel, T_world_object_0: np.ndarray, finger: np.ndarray,
                           yaw: float | None = None) -> np.ndarray:
        """(T, 4, 4): the nominal world's replay of the push (which needs no push direction)."""
        params = self._params(self.ground_friction_, self.finger_friction_, self.mass_scale_, *self.com_offset_[:2])
        return self._replay(model, params, T_world_object_0, finger)

    def _replay(self, model: ObjectModel, params: WorldParams, T_world_object_0: np.ndarray,
                finger: np.ndarray) -> np.ndarray:
        substeps = PHYSICS_HZ // SAMPLE_HZ
        with PushWorld(model, params) as world:
            world.place_object(T_world_object_0)
            world.place_finger(finger[0])
            poses = [world.object_pose()]
            for target in finger[1:]:
                world.move_finger(target)
                world.step(substeps)
                poses.append(world.object_pose())
        return np.stack(poses)
