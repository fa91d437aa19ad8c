"""The tracker flows: `track --from D` replays D's camera episodes; `track-exp` records the tracker
paper's scenarios and replays them; `track-bootstrap` learns the motion model from the tracker's
own tracks of filmed pushes, round after round.

Each learned tracker needs a forward model of the tracked object: the config's `model` file, or a
`multi_expert` fitted on `train_trials` pushes of that object simulated without a camera.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.checks import has_camera
from pipeline.configs import ScenarioSettings, TrackBootstrapConfig, TrackConfig, TrackExpConfig, TrackingSettings
from pipeline.flows.recordings import DatasetPart, recordings_from, simulate_parts
from pipeline.run import RunContext
from schemas.errors import InputError
from stages.common.mcap_io import RecordingReader
from stages.push.evaluate import fit_model
from stages.push.camera import CameraParams
from stages.push.extract import extract_push
from stages.track.bootstrap import FILM, bootstrap_reference, bootstrap_round, summarise_bootstrap
from stages.track.replay import LOST_BOUND, summarise_track, track_scenario

FULL_OCCLUDER = (0.25, 0.25)  # m: a panel that hides the whole box from the camera, as a passing hand would
TRAIN_IDS = 10_000_000  # training pushes are numbered from here, apart from the tracked episodes
FILM_IDS = 20_000_000  # and track-bootstrap's film from here
SCENARIO_IDS = {"accuracy": 0, "occlusion": 100_000, "blur": 200_000, "occlusion_blur": 300_000,
                "occlusion_full": 400_000}


def track(ctx: RunContext, config: TrackConfig) -> None:
    """`--from` camera episodes (the CLI insists on one) → (forward model per object) → track[replay]
    → track-summary → report."""
    by_object: dict[str, list[Path]] = {}
    for path in recordings_from(ctx):
        if has_camera(path):  # a run may also hold pushes filmed by no camera
            by_object.setdefault(_metadata_of(path, "object"), []).append(path)
    objects = sorted(by_object)
    training = simulate_parts(ctx, _training_parts(config, objects), config)
    models = _forward_models(ctx, config, objects, training)
    scenarios = {("replay" if len(objects) == 1 else f"replay-{name}"): (by_object[name], models.get(name))
                 for name in objects}
    _track(ctx, config, "replay", scenarios)


def track_exp(ctx: RunContext, config: TrackExpConfig) -> None:
    """simulate the chosen scenarios with the camera, and the models' training pushes without →
    model per object → track[SCENARIO] → track-summary → report."""
    scenarios = _scenarios(config)
    objects = sorted({obj for obj, _, _ in scenarios.values()})
    by_dataset = _by_dataset(simulate_parts(ctx, _scenario_parts(scenarios) + _training_parts(config, objects), config))
    training = [path for name, paths in by_dataset.items() if name.startswith("train_") for path in paths]
    models = _forward_models(ctx, config, objects, training)
    _track(ctx, config, "track-exp", {name: (by_dataset[name], models.get(obj))
                                      for name, (obj, _, _) in scenarios.items()})


def track_bootstrap(ctx: RunContext, config: TrackBootstrapConfig) -> None:
    """simulate the film and the scenarios with the camera → extract → bootstrap[0] (static) →
    bootstrap[1..rounds] (each with the model the round before learned from its tracks), beside
    bootstrap-reference (the learner on the film's truth) → bootstrap-summary → report."""
    scenarios = _scenarios(config)
    film = DatasetPart(FILM, config.object, "random", [FILM_IDS + i for i in range(config.film_pushes)],
                       camera=config.camera)
    by_dataset = _by_dataset(simulate_parts(ctx, [film] + _scenario_parts(scenarios), config))
    tables = ctx.run("extract", extract_push, {"camera_trials": 0},
                     {"episodes": [path for paths in by_dataset.values() for path in paths]})
    inputs = {FILM: by_dataset[FILM], "push_steps": [tables["tables/push_steps.parquet"]],
              "trials": [tables["tables/trials.parquet"]],
              **{f"episodes-{name}": by_dataset[name] for name in scenarios}}
    settings = {"scenarios": list(scenarios), "finger_radius": config.world.finger_radius,
                "filter_params": asdict(config.filter), "lost_bound": config.lost_bound, "seed": config.seed}
    reference = ctx.submit("bootstrap-reference", bootstrap_reference, settings, inputs)
    outputs, model = [], []
    for number in range(config.rounds + 1):
        output = ctx.run(f"bootstrap[{number}]", bootstrap_round,
                         {**settings, "round_number": number, "rounds": config.rounds,
                          "smooth_seconds": config.smooth_seconds}, {**inputs, "model": model})
        outputs.append(output)
        model = [path for path in output.values() if path.suffix == ".joblib"]
    outputs += ctx.wait([reference], label="bootstrap-reference")
    parts = [path for output in outputs for path in output.values()]
    test = next(iter(scenarios))
    ctx.run("bootstrap-summary", summarise_bootstrap, {"test_scenario": test},
            {"episodes": [p for p in parts if p.name.startswith("bootstrap-") and p.suffix == ".parquet"],
             "poses": [p for p in parts if p.name.startswith("bootstrap_poses-")],
             "models": [p for p in parts if p.suffix == ".joblib"],
             "push_steps": inputs["push_steps"], "trials": inputs["trials"], "test_episodes": by_dataset[test]})


def _scenarios(config: ScenarioSettings) -> dict[str, tuple[str, int, CameraParams]]:
    """The chosen scenarios: per name, the object pushed, how many pushes and the camera filming them."""
    blurred = replace(config.camera, blur_subframes=config.blur_subframes)
    hidden = replace(config.camera, occluder=True, occluder_size=FULL_OCCLUDER, occluder_follows=True,
                     occluder_from=config.occlusion_from, occluder_until=config.occlusion_from + config.occlusion_seconds)
    every = {
        "accuracy": (config.object, config.pushes, config.camera),
        "occlusion": (config.object, config.hard_pushes, replace(config.camera, occluder=True)),
        "occlusion_full": (config.object, config.hard_pushes, hidden),
        "blur": (config.topple_object, config.hard_pushes, blurred),
        "occlusion_blur": (config.topple_object, config.hard_pushes, replace(blurred, occluder=True)),
    }
    return {name: every[name] for name in config.scenarios}


def _scenario_parts(scenarios: dict[str, tuple[str, int, CameraParams]]) -> list[DatasetPart]:
    return [DatasetPart(name, obj, "random", [SCENARIO_IDS[name] + i for i in range(count)], camera=camera)
            for name, (obj, count, camera) in scenarios.items()]


def _by_dataset(paths: list[Path]) -> dict[str, list[Path]]:
    """Recordings grouped by the data set they belong to."""
    grouped: dict[str, list[Path]] = {}
    for path in paths:
        grouped.setdefault(_metadata_of(path, "dataset"), []).append(path)
    return grouped


def _needs_model(config: TrackingSettings) -> bool:
    return bool(set(config.trackers) - {"static"})


def _training_parts(config: TrackingSettings, objects: list[str]) -> list[DatasetPart]:
    """The pushes (no camera) each object's forward model is fitted on, unless a `model` is given."""
    if not _needs_model(config) or config.model:
        return []
    off = replace(config.camera, enabled=False)
    return [DatasetPart(f"train_{name}", name, "random",
                        [TRAIN_IDS + 100_000 * index + i for i in range(config.train_trials)], camera=off)
            for index, name in enumerate(objects)]


def _forward_models(ctx: RunContext, config: TrackingSettings, objects: list[str],
                    training: list[Path]) -> dict[str, Path]:
    """Per object, the forward model the learned trackers use: the config's, or one fitted now."""
    if not _needs_model(config):
        return {}
    if config.model:
        if len(objects) > 1:
            raise InputError(f"one forward model cannot serve the run's objects {', '.join(objects)}: "
                             "leave `model` empty to fit one per object", source="config", field="model")
        return {name: ctx.digest_files([Path(config.model)])[0] for name in objects}
    tables = ctx.run("extract", extract_push, {"camera_trials": 0}, {"episodes": training})
    inputs = {"push_steps": [tables["tables/push_steps.parquet"]], "trials": [tables["tables/trials.parquet"]]}
    handles = [ctx.submit(f"model[{name}]", fit_model,
                          {"experiment": f"track_{name}", "predictor": "multi_expert", "pool_trials": None,
                           "finger_radius": config.world.finger_radius, "train_dataset": f"train_{name}"},
                          inputs) for name in objects]
    outputs = ctx.wait(handles, label="model")
    return {name: next(path for path in output.values() if path.suffix == ".joblib")
            for name, output in zip(objects, outputs)}


def track_and_summarise(ctx: RunContext, experiment: str, scenarios: dict[str, tuple[list[Path], Path | None]],
                        *, trackers: list[str], filter_params: dict | None = None, lost_bound: float = LOST_BOUND,
                        seed: int = 0, rerun_episodes: int = 1, trust_model: bool = False) -> None:
    """track[SCENARIO] per scenario (its episodes and forward model), fanned out; then track-summary."""
    settings = {"experiment": experiment, "trackers": trackers, "filter_params": filter_params,
                "lost_bound": lost_bound, "seed": seed, "rerun_episodes": rerun_episodes, "trust_model": trust_model,
                "blueprint": FLOW_BLUEPRINTS["track"]}
    handles = [ctx.submit(f"track[{name}]", track_scenario, {**settings, "scenario": name},
                          {"episodes": paths, **({"predictor": [model]} if model is not None else {})})
               for name, (paths, model) in scenarios.items()]
    outputs = ctx.wait(handles, label="track")
    parts = [path for output in outputs for path in output.values()]
    ctx.run("track-summary", summarise_track, {"experiment": experiment},
            {"poses": [p for p in parts if p.name.startswith("track_poses-")],
             "results": [p for p in parts if p.name.startswith("track_results-")]})


def _track(ctx: RunContext, config: TrackingSettings, experiment: str,
           scenarios: dict[str, tuple[list[Path], Path | None]]) -> None:
    track_and_summarise(ctx, experiment, scenarios, trackers=list(config.trackers),
                        filter_params=asdict(config.filter), lost_bound=config.lost_bound, seed=config.seed,
                        rerun_episodes=config.rerun_episodes, trust_model=config.trust_model)


def _metadata_of(path: Path, key: str) -> str:
    """A recording's `object` or `dataset`: a batch records one object of one data set."""
    with RecordingReader(path) as reader:
        batch = reader.metadata().get("batch", {})
    if key not in batch:
        raise InputError(f"the recording's batch metadata has no '{key}'", source=path, field="metadata")
    return batch[key]
