"""Stage `simulate`: run a batch of push trials in the world and record them to one MCAP file.

Each trial lasts 10 s and is sampled every 1/15 s (150 steps after the initial one); physics runs
at 240 Hz in between, and the camera, when on, renders at its own rate (30 Hz by default). The
recording holds what a robot would have: the finger pose, the object pose as a tracker would
observe it (with noise), camera frames and calibration, and, on its own channel, the exact pose
for evaluation only. Trial k occupies log times [k·20 s, k·20 s + 10 s]; message sequence numbers
are step indices (frame indices on camera channels).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from schemas.errors import InputError
from stages.common import se3
from stages.common.bullet import pybullet
from stages.common.mcap_io import RecordingWriter
from stages.push.camera import CameraParams
from stages.push.noise import NoiseParams, TrackerNoise
from stages.push.objects import ObjectModel, load_object
from stages.push.plans import POLYFLAP_FAMILIES, TRIAL_SECONDS, sample_push
from stages.push.world import PHYSICS_HZ, PushWorld, WorldParams

SAMPLE_HZ = 15
TRIAL_WINDOW_NS = 20_000_000_000
SETTLE_SECONDS = 0.3
DEFAULT_DATASET = "pushes"


def trial_seed(seed: int, trial: int) -> np.random.SeedSequence:
    """The random stream of one trial: independent of batch layout and worker."""
    return np.random.SeedSequence([seed, trial])


def _params(cls, values: dict):
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def simulate_batch(out_dir: Path, inputs: dict, *, batch: int, trials: list[int], object: str, family: str,
                   seed: int, world: dict, noise: dict, camera: dict | None = None, dataset: str = DEFAULT_DATASET,
                   flange_angles: list[float] | None = None, start_region: float = 0.05) -> dict:
    """Simulate `trials` (global trial indices) into `episodes/[DATASET-]batch-NNNN.mcap`.

    Args:
        out_dir: the stage's output folder.
        inputs: unused (the world needs no input files).
        batch: batch index, names the file.
        trials: the global indices of this batch's trials; each trial's randomness derives from
            (seed, trial) alone.
        object: object model name or file.
        family: push family.
        seed: the run's seed.
        world: `WorldParams` fields.
        noise: `NoiseParams` fields of the observed pose's noise.
        camera: `CameraParams` fields (off when absent).
        dataset: which data set of the run the trials belong to (an experiment may have a training
            and a test set); recorded with every trial.
        flange_angles: for the polyflap, a range (degrees) to draw each trial's flange angle from.
        start_region: half width of the square the object starts in, m.

    Returns:
        Counts for the manifest.

    Raises:
        InputError: the finger touched the object in none of the batch's pushes, naming the
            object: its tables would teach a model nothing about pushing.
    """
    params = _params(WorldParams, world)
    camera_params = _params(CameraParams, camera or {})
    prefix = "" if dataset == DEFAULT_DATASET else f"{dataset}-"
    path = out_dir / "episodes" / f"{prefix}batch-{batch:04d}.mcap"
    path.parent.mkdir(parents=True, exist_ok=True)
    frames, touched, sim, current = 0, 0, None, None
    with RecordingWriter(path) as rec:
        rec.metadata("batch", {"batch": str(batch), "dataset": dataset, "object": object, "family": family,
                               "seed": str(seed), "world": json.dumps(asdict(params)),
                               "camera": json.dumps(asdict(camera_params)), "pybullet": str(pybullet.getAPIVersion()),
                               "sample_hz": str(SAMPLE_HZ), "physics_hz": str(PHYSICS_HZ)})
        try:
            for trial in trials:
                name = _trial_object(object, flange_angles, seed, trial)
                if name != current:  # a new model needs a world of its own
                    if sim is not None:
                        sim.close()
                    sim, current = PushWorld(load_object(name), params, friction_seed=seed, camera=camera_params), name
                trial_frames, trial_touched = _simulate_trial(sim, rec, trial, batch, dataset, name, family, seed,
                                                              _params(NoiseParams, noise), start_region)
                frames += trial_frames
                touched += trial_touched
        finally:
            if sim is not None:
                sim.close()
    if trials and not touched:
        raise InputError(f"the finger touched the object in none of {len(trials)} pushes (family '{family}'): "
                         "is it too small or too flat for the finger to reach?", source=object, field="object")
    return {"trials": len(trials), "steps": len(trials) * (int(TRIAL_SECONDS * SAMPLE_HZ) + 1), "frames": frames,
            "touched": touched}


def _trial_object(object: str, flange_angles: list[float] | None, seed: int, trial: int) -> str:
    """The object of one trial: `object` itself, or a polyflap with the trial's own flange angle."""
    if flange_angles is None:
        return object
    if not object.startswith("polyflap"):
        raise ValueError(f"flange angles need a polyflap, not '{object}'")
    angle_seed = trial_seed(seed, trial).spawn(3)[2]
    return f"polyflap:{np.random.default_rng(angle_seed).uniform(*flange_angles):.1f}"


def _simulate_trial(sim: PushWorld, rec: RecordingWriter, trial: int, batch: int, dataset: str, object: str,
                    family: str, seed: int, noise: NoiseParams, start_region: float) -> tuple[int, bool]:
    """Simulate and record one trial; its camera frame count and whether the finger touched the object."""
    model = sim.model
    # Separate streams: the noise settings never change which pushes the world makes.
    world_seed, noise_seed = trial_seed(seed, trial).spawn(2)
    rng = np.random.default_rng(world_seed)
    tracker = TrackerNoise(noise, 1.0 / SAMPLE_HZ, np.random.default_rng(noise_seed))
    T_start = _start_pose(sim, model, rng, start_region, canonical=family in POLYFLAP_FAMILIES)
    plan = sample_push(model, T_start, rng, sim.params.finger_radius, family)
    sim.place_finger(plan.finger_at(0.0))
    sim.step(int(SETTLE_SECONDS * PHYSICS_HZ))
    t0 = trial * TRIAL_WINDOW_NS
    rec.json("/push/plan", t0, 0, plan.to_message(trial))
    camera = sim.camera
    tick_hz = camera.params.fps if camera is not None else SAMPLE_HZ
    if tick_hz % SAMPLE_HZ or PHYSICS_HZ % tick_hz:
        raise ValueError(f"camera fps must be a multiple of {SAMPLE_HZ} dividing {PHYSICS_HZ}, got {tick_hz}")
    if camera is not None:
        _record_camera_setup(rec, sim, t0, T_start)
    ticks_per_sample = tick_hz // SAMPLE_HZ
    touched = False
    for tick in range(int(TRIAL_SECONDS * tick_hz) + 1):
        t = tick / tick_hz
        image = None
        if sim.occluder is not None:
            _stand_occluder(sim, t, T_start)
        if tick:
            sim.move_finger(plan.finger_at(t))
            image = _advance(sim, PHYSICS_HZ // tick_hz)
        elif camera is not None:
            image = camera.render()
        t_ns = t0 + round(t * 1e9)
        if image is not None:
            rec.image("/camera/image", t_ns, tick, image, "camera", "jpeg", camera.params.jpeg_quality)
        if tick % ticks_per_sample == 0:
            touched |= _record_step(rec, sim, trial, tick // ticks_per_sample, t_ns, tracker)
    rec.metadata(f"trial/{trial:06d}", {"trial": str(trial), "batch": str(batch), "dataset": dataset, "object": object,
                                        "family": family, "seed": str(seed), "start_ns": str(t0),
                                        "end_ns": str(t0 + round(TRIAL_SECONDS * 1e9)),
                                        "steps": str(int(TRIAL_SECONDS * SAMPLE_HZ) + 1)})
    return (int(TRIAL_SECONDS * tick_hz) + 1 if camera is not None else 0), touched


def _advance(sim: PushWorld, substeps: int) -> np.ndarray | None:
    """Step physics over one tick; with a camera, return the frame exposed over it.

    With motion blur the frame is the mean of renders spread over the tick, as a camera's
    exposure integrates a moving scene.
    """
    if sim.camera is None:
        sim.step(substeps)
        return None
    renders = max(1, sim.camera.params.blur_subframes)
    if renders == 1:
        sim.step(substeps)
        return sim.camera.render()
    bounds = np.linspace(0, substeps, renders + 1).round().astype(int)
    total = np.zeros((sim.camera.params.height, sim.camera.params.width, 3))
    for chunk in np.diff(bounds):
        sim.step(int(chunk))
        total += sim.camera.render()
    return (total / renders).round().astype(np.uint8)


def _stand_occluder(sim: PushWorld, t: float, T_start: np.ndarray) -> None:
    """The occluder at time `t` of the push: out of the scene outside its time, else in front of
    the object where it is now (`occluder_follows`) or where it began."""
    params = sim.camera.params
    if not params.occluder_from <= t <= params.occluder_until:
        sim.place_occluder(None)
    elif params.occluder_follows:
        sim.place_occluder(sim.object_pos_quat()[0])
    else:
        sim.place_occluder(T_start[:3, 3])


def _record_camera_setup(rec: RecordingWriter, sim: PushWorld, t0: int, T_start: np.ndarray) -> None:
    camera = sim.camera
    rec.calibration("/camera/calibration", t0, "camera", camera.params.width, camera.params.height, camera.K)
    position, quat = se3.to_pos_quat(camera.T_world_camera)
    rec.transform("/tf", t0, 0, "world", "camera", position, quat)


def _start_pose(sim: PushWorld, model: ObjectModel, rng: np.random.Generator, region: float,
                canonical: bool) -> np.ndarray:
    """A random resting pose on the table, at a random position and yaw.

    Upright objects (and polyflaps for flange pushes) start in their canonical pose; others are
    dropped from a random orientation and left to settle, so each resting pose occurs as often as
    the object falls into it.
    """
    x, y = rng.uniform(-region, region, size=2)
    yaw = rng.uniform(-np.pi, np.pi)
    if model.upright or canonical:
        T = se3.from_euler6(np.array([0.0, 0.0, yaw, x, y, model.rest_height() + 1e-4]))
        sim.place_object(T)
        return T
    T_drop = se3.from_pos_quat(np.array([x, y, float(np.abs(model.mesh()[0]).max()) + 0.01]),
                               Rotation.random(rng=rng).as_quat())
    sim.place_object(T_drop)
    sim.settle()
    return sim.object_pose()


def _perturb(quat_xyzw: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """The rotation `quat_xyzw` followed by a small world-frame rotation `rotvec` (rad).

    Written out rather than through scipy's Rotation, which costs more than the physics step here.
    """
    angle = float(np.linalg.norm(rotvec))
    axis = rotvec / angle if angle > 0 else rotvec
    noise = np.append(axis * np.sin(angle / 2.0), np.cos(angle / 2.0))
    (x1, y1, z1, w1), (x2, y2, z2, w2) = noise, quat_xyzw
    product = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    return product if product[3] >= 0 else -product


def _record_step(rec: RecordingWriter, sim: PushWorld, trial: int, step: int, t_ns: int,
                 tracker: TrackerNoise) -> bool:
    """Record one step's poses and contact; whether finger and object touch."""
    position, quat = sim.object_pos_quat()
    position_error, rotation_error = tracker.sample()
    noisy_position = position + position_error
    noisy_quat = _perturb(quat, rotation_error)
    rec.pose("/finger/pose", t_ns, step, sim.finger_position(), np.array([0.0, 0.0, 0.0, 1.0]))
    rec.pose("/object/pose", t_ns, step, noisy_position, noisy_quat)
    rec.pose("/object/pose_true", t_ns, step, position, quat)
    in_contact = sim.in_contact()
    rec.json("/push/contact", t_ns, step, {"trial": trial, "step": step, "in_contact": in_contact,
                                           "finger_object_distance": float(sim.finger_object_distance())})
    return in_contact
