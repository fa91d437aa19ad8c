"""Stage `simulate-grasps`: balanced grasps of one object under one strategy, recorded to MCAP.

Grasps are drawn until the requested numbers of stable and of unstable ones are recorded (or the
attempts run out), as the papers' data sets were: a grasp whose class is already full is dropped.
An object that has given no grasp of a wanted class in `give_up_attempts` attempts stops the
stage with an error naming it: the set could not be balanced, and the attempts left would be
spent for nothing.
Each grasp is recorded from the first contact to the static state: the six pads' images and the
seven joints at every sample, the palm and object poses, and at the end its result (strategy,
preshape, approach, the object-relative gripper pose, level, stable, ε). Grasp k of the file
occupies log times [k·10 s, k·10 s + closing time].

Each attempt's randomness derives from (seed, object, strategy, shard, attempt) alone, so the
same seed gives byte-identical recordings.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import asdict
from pathlib import Path

import numpy as np

from schemas.channels import GRASP_TOPICS
from schemas.errors import InputError
from stages.common import se3
from stages.common.mcap_io import RecordingWriter
from stages.grasp import hand
from stages.grasp.episode import GraspEpisode, GraspSetup, run_grasp
from stages.grasp.exploration import EXPLORATIONS, seeds_of
from stages.grasp.objects import grasp_object, object_label
from stages.grasp.physical_test import ShakeParams
from stages.grasp.tactile import TactileParams
from stages.grasp.world import GraspWorld, GraspWorldParams

GRASP_WINDOW_NS = 10_000_000_000


def attempt_seed(seed: int, object: str, strategy: str, shard: int, attempt: int) -> np.random.SeedSequence:
    """The random stream of one attempt: independent of the other attempts and of the workers."""
    return np.random.SeedSequence([seed, zlib.crc32(object.encode()), zlib.crc32(strategy.encode()), shard, attempt])


def simulate_grasps(out_dir: Path, inputs: dict, *, object: str, strategy: str, scales: list[float], shard: int,
                    stable: int, unstable: int, max_attempts: int, seed: int, world: dict, tactile: dict,
                    shake: dict, setup: dict, give_up_attempts: int | None = None) -> dict:
    """Record `stable` stable and `unstable` unstable grasps into `episodes/grasps-OBJECT-STRATEGY-NN.mcap`
    (OBJECT: the object's name, or its mesh file's stem).

    Args:
        out_dir: the stage's output folder.
        inputs: unused.
        object: grasp object name; each attempt draws one of `scales`.
        strategy: grasp strategy.
        shard: which share of the object's and strategy's grasps this is (names the file, seeds it).
        stable, unstable: how many of each to record.
        max_attempts: attempts at most, touching or not.
        give_up_attempts: attempts after which a wanted class with no grasp yet stops the stage
            (None: never).
        seed: the run's seed.
        world, tactile, shake, setup: `GraspWorldParams`, `TactileParams`, `ShakeParams` and
            `GraspSetup` fields.

    Returns:
        Counts for the manifest: attempts, misses, recorded stable and unstable grasps.

    Raises:
        InputError: naming the object, when `give_up_attempts` attempts gave no grasp of a class
            still wanted.
    """
    params, pads, shaking, grasp_setup = settings_from(world, tactile, shake, setup)
    label = object_label(object)
    path = out_dir / "episodes" / f"grasps-{label}-{strategy}-{shard:02d}.mcap"
    path.parent.mkdir(parents=True, exist_ok=True)
    wanted = {True: stable, False: unstable}
    counts = {"attempts": 0, "misses": 0, "stable": 0, "unstable": 0}
    worlds: dict[float, GraspWorld] = {}
    seeds = seeds_of(object, strategy) if strategy in EXPLORATIONS else ()
    try:
        with RecordingWriter(path) as rec:
            rec.metadata("grasps", {"object": object, "strategy": strategy, "shard": str(shard), "seed": str(seed),
                                    "scales": json.dumps(list(scales)), "world": json.dumps(asdict(params)),
                                    "tactile": json.dumps(asdict(pads)), "shake": json.dumps(asdict(shaking))})
            for topic in sorted(GRASP_TOPICS):  # a shard that records nothing still has the channels
                rec.declare(topic)
            recorded = 0
            for attempt in range(max_attempts):
                if not any(wanted.values()):
                    break
                if attempt == give_up_attempts:
                    _give_up_if_a_class_is_missing(object, strategy, counts, wanted)
                counts["attempts"] += 1
                rng = np.random.default_rng(attempt_seed(seed, object, strategy, shard, attempt))
                scale = float(scales[rng.integers(len(scales))])
                if scale not in worlds:
                    worlds[scale] = GraspWorld(grasp_object(object, scale), params, pads)
                episode = run_grasp(worlds[scale], strategy, rng, grasp_setup, shaking, seeds)
                if episode is None:
                    counts["misses"] += 1
                    continue
                if wanted[episode.outcome.stable] == 0:
                    continue
                wanted[episode.outcome.stable] -= 1
                counts["stable" if episode.outcome.stable else "unstable"] += 1
                grasp_id = f"{label}-{strategy}-{shard:02d}-{attempt:05d}"
                record_grasp(rec, recorded * GRASP_WINDOW_NS, grasp_id, object, scale, episode)
                recorded += 1
            if give_up_attempts is not None and counts["attempts"] >= give_up_attempts:
                _give_up_if_a_class_is_missing(object, strategy, counts, wanted)
            rec.metadata("attempts", {key: str(value) for key, value in counts.items()})
    finally:
        for each in worlds.values():
            each.close()
    return counts


def _give_up_if_a_class_is_missing(object: str, strategy: str, counts: dict, wanted: dict) -> None:
    missing = [name for name, stable in (("stable", True), ("unstable", False)) if wanted[stable] and not counts[name]]
    if missing:
        raise InputError(f"no {missing[0]} grasp in {counts['attempts']} attempts by strategy '{strategy}' "
                         f"({counts['misses']} missed the object): its set cannot be balanced "
                         "(give_up_attempts stops here)", source=object, field="objects")


def settings_from(world: dict, tactile: dict, shake: dict, setup: dict
                  ) -> tuple[GraspWorldParams, TactileParams, ShakeParams, GraspSetup]:
    """A stage's plain settings (lists where the config had tuples) as the world's dataclasses."""
    def tuples(values: dict) -> dict:
        return {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}

    return GraspWorldParams(**tuples(world)), TactileParams(**tactile), ShakeParams(**shake), GraspSetup(**tuples(setup))


def record_grasp(rec: RecordingWriter, t0: int, grasp_id: str, object: str, scale: float, episode: GraspEpisode) -> None:
    """One grasp's samples and its result, from log time `t0` on."""
    first = episode.samples[0].t
    for k, sample in enumerate(episode.samples):
        t = sample.t - first
        t_ns = t0 + int(round(t * 1e9))
        rec.json("/grasp/tactile", t_ns, k, {"grasp": grasp_id, "sample": k, "t": t,
                                             "pads": {name: image.tolist() for name, image in sample.tactile.items()}})
        rec.json("/grasp/joints", t_ns, k, {"grasp": grasp_id, "sample": k, "t": t, "names": list(hand.JOINTS),
                                            "positions": sample.joints})
        rec.pose("/grasp/hand_pose", t_ns, k, *se3.to_pos_quat(sample.T_world_hand))
        rec.pose("/grasp/object_pose", t_ns, k, *se3.to_pos_quat(sample.T_world_object))
    plan, outcome = episode.plan, episode.outcome
    position, quat = se3.to_pos_quat(episode.T_object_hand)

    def finite(value: float) -> float | None:
        return float(value) if np.isfinite(value) else None

    rec.json("/grasp/result", t_ns, len(episode.samples), {
        "grasp": grasp_id, "object": object, "scale": scale, "placement": episode.placement,
        "strategy": plan.strategy, "preshape": plan.preshape,
        "preshape_joints": [plan.rotation, plan.proximal, plan.distal], "approach": plan.approach,
        "approach_angle": plan.angle_to_gravity(), "standoff": episode.standoff,
        "object_hand_position": position, "object_hand_quat": quat, "level": outcome.level,
        "stable": outcome.stable, "slip_translation": finite(outcome.slip_translation),
        "slip_rotation": finite(outcome.slip_rotation_deg), "epsilon_force": episode.qualities["epsilon_force"],
        "epsilon_torque": episode.qualities["epsilon_torque"],
        "epsilon_cmc": finite(episode.qualities["epsilon_cmc"]), "samples": len(episode.samples)})
