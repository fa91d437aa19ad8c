"""The config of every flow: typed dataclasses whose defaults are the embedded default run.

Keys given here are contracts (`--set trials=90`, `--set object=polyflap`, `--set seed=N`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from pipeline.home import PROJECT_ROOT
from schemas.errors import InputError
from schemas.ranges import NonNegativeInt, Positive, PositiveInt, Range
from stages.common.model_files import check_model_file
from stages.grasp.bts3 import scan_bts3
from stages.grasp.closed_loop import POLICIES
from stages.grasp.episode import PLACEMENTS, GraspSetup
from stages.grasp.evaluate_touch import ORIENTATIONS as TOUCH_ORIENTATIONS
from stages.grasp.evaluate_touch import PROTOCOLS, TOUCH_CLASSIFIERS
from stages.grasp.execution import AnalyticThresholds, Uncertainty
from stages.grasp.exploration import EXPLORATIONS, seeds_of
from stages.grasp.objects import grasp_object
from stages.grasp.physical_test import LEVELS, ShakeParams
from stages.grasp.simulate import GRASP_WINDOW_NS
from stages.grasp.planner import OFFSETS
from stages.grasp.strategies import PRESHAPES, STRATEGIES, paper_strategies
from stages.grasp.touch_features import TOUCH_FEATURES
from stages.grasp.tactile import TactileParams
from stages.grasp.world import GraspWorldParams
from stages.push.ablation import VARIANTS
from stages.push.camera import CameraParams
from stages.push.evaluate import PREDICTORS
from stages.push.experts import TUNING_PUSHES
from stages.push.mit_push import TIP_RADIUS, parse_name, scan_mit_push
from stages.push.noise import NoiseParams
from stages.push.objects import load_object
from stages.push.plans import FAMILIES, POLYFLAP_FAMILIES, TRIAL_SECONDS
from stages.push.product_of_experts import DEFAULT_MAXITER, DEFAULT_POPSIZE
from stages.push.simulate import SAMPLE_HZ
from stages.push.world import WorldParams
from stages.track.particle_filter import FilterParams

MAX_TRIALS = 100_000  # pushes or grasp sequences of one set: bounded so that a typo cannot ask for weeks
Trials = Annotated[int, Range(ge=1, le=MAX_TRIALS)]
Count = Annotated[int, Range(ge=0, le=MAX_TRIALS)]  # any other number of things a run makes, uses or shows


@dataclass(frozen=True)
class RecordingSettings:
    """How pushes are simulated and recorded, whatever is pushed: what `simulate` reads besides the trials."""

    seed: NonNegativeInt = 0
    batch_size: PositiveInt = 4
    world: WorldParams = field(default_factory=WorldParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    camera: CameraParams = field(default_factory=CameraParams)

    def validate(self) -> None:
        """Reject values no stage could use, naming the key (ranges are checked on resolution)."""
        _check_camera_fps(self.camera.fps, "camera.fps")
        if self.camera.occluder_from > self.camera.occluder_until:
            raise InputError("must not come before camera.occluder_from", source="config", field="camera.occluder_until")


@dataclass(frozen=True)
class PushRecordingConfig(RecordingSettings):
    """Pushes of one object from one push family."""

    object: str = "box"
    family: str = "random"
    trials: Trials = 8

    def validate(self) -> None:
        super().validate()
        model = load_object(self.object)  # an unknown name or an unreadable file fails here, naming it
        if self.family not in FAMILIES:
            raise InputError(f"unknown push family '{self.family}' (known: {', '.join(FAMILIES)})",
                             source="config", field="family")
        if self.family in POLYFLAP_FAMILIES and not model.name.startswith("polyflap"):
            raise InputError(f"push family '{self.family}' needs a polyflap object", source="config", field="family")


@dataclass(frozen=True)
class PushSimConfig(PushRecordingConfig):
    """`push-sim`: record pushes of one object for the forward models (camera off) or the tracker (on)."""

    trials: Trials = 90
    batch_size: PositiveInt = 10
    camera_trials: Count = 1  # trials whose camera frames are shown in Rerun


@dataclass(frozen=True)
class DemoConfig(PushRecordingConfig):
    """The demo: a few pushes of a box, learned and reference predictors, cross-validated; a few
    grasps of a cylinder, classified; the closed-loop planner on a held-out object, calibrated on
    those grasps; where the shared data sets are beside the project, real grasps judged by the
    SVM (`real`, a small `grasp-real`); and a small self-extending learner that knows a box and a
    polyflap and meets a wedge (`self_extension`, a small `push-self-extend` whose modules of ten
    pushes keep the experts' start bandwidths: two held-out pushes would decide little)."""

    folds: Count = 2
    n_points: Count = 200
    predictors: tuple[str, ...] = ("multi_expert", "regression", "physics", "static", "constant_velocity")
    horizon_trials: Count = 1  # test pushes per fold that also give h-step errors (`push_horizons`; 0: none)
    track_pushes: Count = 1  # camera pushes tracked with and without the learned model (0: none)
    track_camera: CameraParams = field(default_factory=lambda: CameraParams(enabled=True, width=320, height=240,
                                                                            focal_px=262.5))
    trackers: tuple[str, ...] = ("static", "learned", "pure_prediction")
    grasps: bool = True  # also record, extract and classify a few grasps (the `grasp` section)
    grasp: GraspExpConfig = field(default_factory=lambda: GraspExpConfig(
        objects=("cylinder",), strategies=("side",), per_class=4, shards=1, max_attempts=200, folds=2,
        experiments=("known",), classifiers=("adaboost", "klr"), features=("tactile+joints", "tactile+pose")))
    plan_grasps: bool = True  # also plan grasps on a held-out object and run the closed loop (needs `grasps`)
    closed_loop: GraspClosedLoopConfig = field(default_factory=lambda: GraspClosedLoopConfig(
        calibration_objects=("cylinder",), objects=("box",), policies=("open_loop", "assess_oneshot"),
        max_hypotheses=6, trials=4, max_attempts=3, repeated_grasps=0))
    real_grasps: bool = True  # also judge the real BTS3 grasps, when the shared data sets are beside the project
    real: GraspRealConfig = field(default_factory=lambda: GraspRealConfig(
        orientations=("both",), classifiers=("svm",), features=("electrodes",), folds=3))
    self_extend: bool = True  # also a small `push-self-extend` (the `self_extension` section)
    self_extension: SelfExtendConfig = field(default_factory=lambda: SelfExtendConfig(
        known=("box", "polyflap"), new=("datasets/objects/wedge.obj",), sequence=("box", "wedge", "polyflap"),
        pushes_per_visit=2, library_trials=10, validation_trials=3, held_out_trials=3, pool_trials=3, candidates=2,
        tuning_pushes=0,
        sessions=3,
        batch_size=4))

    def validate(self) -> None:
        super().validate()
        if self.grasps:
            self.grasp.validate()
        if self.plan_grasps:
            if not self.grasps:
                raise InputError("the closed loop calibrates on the demo's grasps: needs grasps = true",
                                 source="config", field="plan_grasps")
            if set(self.closed_loop.calibration_objects) != set(self.grasp.objects):
                raise InputError(f"the demo calibrates on its grasps' objects {list(self.grasp.objects)}: name "
                                 "those", source="config", field="closed_loop.calibration_objects")
            self.closed_loop.validate()
        if self.real_grasps and self.real.folder().is_dir():
            self.real.validate()
        if self.self_extend:
            self.self_extension.validate()
        if not 2 <= self.folds <= self.trials:
            raise InputError(f"must be between 2 and trials={self.trials}", source="config", field="folds")
        if self.track_pushes and not self.track_camera.enabled:
            raise InputError("the tracked pushes need the camera on", source="config", field="track_camera.enabled")
        _check_camera_fps(self.track_camera.fps, "track_camera.fps")
        _check_trackers(self.trackers)


@dataclass(frozen=True)
class PushExperimentConfig(RecordingSettings):
    """An experiment of the push paper's Table I; each `push-exp*` flow has the paper's sizes as defaults.

    The objects and push families of each experiment are fixed by its flow. `trials` lists the
    training-set sizes (the first N trials of the training data); `folds` is the cross-validation
    of experiments that test on their training data set; `test_trials` sizes the test set of the
    transfer experiments (new push direction, new shape); the first `horizon_trials` test pushes of
    each fold also give h-step errors (`push_horizons`; each costs about five pushes' predictions).
    The experts choose their bandwidths on each training pool by the open-loop error of at most
    `tuning_pushes` held-out training pushes (five candidates each; below 2: the start bandwidths).
    """

    trials: tuple[Trials, ...] = (900,)
    tuning_pushes: NonNegativeInt = TUNING_PUSHES
    test_trials: Count = 100
    folds: Count = 10
    batch_size: PositiveInt = 30
    n_points: Count = 100
    rerun_trials: Count = 3
    horizon_trials: Count = 3
    predictors: tuple[str, ...] = ("multi_expert", "single_expert", "regression", "static", "constant_velocity")

    def validate(self) -> None:
        super().validate()
        if not self.trials or min(self.trials) < 2:
            raise InputError("needs training-set sizes of at least 2 trials", source="config", field="trials")
        if self.folds < 2:
            raise InputError("must be at least 2", source="config", field="folds")
        if self.test_trials < 1:
            raise InputError("must be at least 1", source="config", field="test_trials")
        from stages.push.evaluate import PREDICTORS

        unknown = [name for name in self.predictors if name not in PREDICTORS]
        if unknown:
            raise InputError(f"unknown predictor '{unknown[0]}' (known: {', '.join(PREDICTORS)})",
                             source="config", field="predictors")


@dataclass(frozen=True)
class Exp1Config(PushExperimentConfig):
    """Exp 1: a polyflap, random pushes, 9/90/900 training trials; the physics baseline takes part."""

    trials: tuple[Trials, ...] = (9, 90, 900)
    predictors: tuple[str, ...] = ("multi_expert", "regression", "physics", "single_expert", "static",
                                   "constant_velocity")


@dataclass(frozen=True)
class Exp2Config(PushExperimentConfig):
    """Exp 2: a small box, random pushes, 9/90/450 training trials."""

    trials: tuple[Trials, ...] = (9, 90, 450)
    predictors: tuple[str, ...] = ("multi_expert", "regression", "static", "constant_velocity")


@dataclass(frozen=True)
class PushAblationConfig(RecordingSettings):
    """`push-ablation`: variants of the product of experts (`stages.push.ablation.VARIANTS`) on the
    same test pushes of `experiments` (push-exp1: `folds`-fold cross-validation over `trials`
    pushes; push-exp3: `trials` training pushes, `test_trials` test pushes of the new direction)."""

    experiments: tuple[str, ...] = ("exp1", "exp3")
    variants: tuple[str, ...] = tuple(VARIANTS)
    trials: Trials = 90
    test_trials: Count = 100
    folds: Count = 10
    batch_size: PositiveInt = 30
    n_points: Count = 100

    def validate(self) -> None:
        super().validate()
        unknown = [name for name in self.experiments if name not in ABLATION_EXPERIMENTS]
        if unknown or not self.experiments:
            raise InputError(f"unknown experiment '{unknown[0] if unknown else ''}' (known: "
                             f"{', '.join(ABLATION_EXPERIMENTS)})", source="config", field="experiments")
        unknown = [name for name in self.variants if name not in VARIANTS]
        if unknown or "full" not in self.variants:
            raise InputError(f"variants must include 'full' and be among {', '.join(VARIANTS)}"
                             + (f"; got '{unknown[0]}'" if unknown else ""), source="config", field="variants")
        if self.trials < 2:
            raise InputError("must be at least 2", source="config", field="trials")
        if not 2 <= self.folds <= self.trials:
            raise InputError(f"must be between 2 and trials ({self.trials})", source="config", field="folds")
        if self.test_trials < 1:
            raise InputError("must be at least 1", source="config", field="test_trials")


ABLATION_EXPERIMENTS = ("exp1", "exp3")  # experiments `push-ablation` knows (`pipeline.flows.ablation`)


@dataclass(frozen=True)
class SelfExtendConfig(RecordingSettings):
    """`push-self-extend`: a library of modules for the `known` objects meets a `sequence` of
    visits, `pushes_per_visit` pushes each, of known and `new` objects (a built-in name or a
    mesh file, `.obj` or `.urdf`, named after its file), identifying, refining and adding modules.

    Each known object's module learns from `library_trials` pushes; as many pushes of each new
    object train its oracle. `validation_trials` held-out pushes per known object choose the
    calibration, with novelty thresholds at the `false_creation_rate` quantile. Transfer and
    learning from scratch are judged on `held_out_trials` further pushes of each new object, after
    1 … `pushes_per_visit` of its sequence pushes. Exploration runs
    `sessions` sessions per known object, each offering `candidates` of its `pool_trials` pushes.
    """

    known: tuple[str, ...] = ("box", "polyflap", "cylinder")
    new: tuple[str, ...] = ("linked_cylinders", "datasets/objects/wedge.obj")
    sequence: tuple[str, ...] = ("box", "linked_cylinders", "polyflap", "wedge", "cylinder", "linked_cylinders",
                                 "box", "wedge")
    pushes_per_visit: Count = 5
    family: str = "random"
    library_trials: Count = 100
    validation_trials: Count = 15
    held_out_trials: Count = 10
    pool_trials: Count = 30
    candidates: Count = 6
    sessions: Count = 40
    false_creation_rate: float = 0.02
    popsize: Count = DEFAULT_POPSIZE  # every module's differential evolution: population per dimension,
    maxiter: Count = DEFAULT_MAXITER  # and generations (`stages.push.product_of_experts`)
    # library pushes each known module's bandwidth search holds out (below 2: the start bandwidths)
    tuning_pushes: NonNegativeInt = TUNING_PUSHES
    batch_size: PositiveInt = 20
    n_points: Count = 100

    def object_names(self) -> dict[str, str]:
        """Every object's name in the tables: a built-in's own, a mesh file's stem."""
        return {entry: Path(entry).stem if Path(entry).suffix else entry for entry in (*self.known, *self.new)}

    def mesh_files(self) -> dict[str, Path]:
        """The new objects given as mesh files, by name, resolved against the project."""
        return {Path(entry).stem: (PROJECT_ROOT / entry if not Path(entry).is_absolute() else Path(entry))
                for entry in self.new if Path(entry).suffix}

    def validate(self) -> None:
        super().validate()
        if len(self.known) < 2:
            raise InputError("needs at least two known objects to tell apart", source="config", field="known")
        for key in ("known", "new"):
            for entry in getattr(self, key):
                path = self.mesh_files().get(Path(entry).stem) if Path(entry).suffix else None
                try:
                    load_object(str(path) if path else entry)
                except InputError as error:
                    raise InputError(f"'{entry}': {error.reason}", source="config",
                                     field=key) from None
        names = list(self.object_names().values())
        if len(set(names)) < len(names):
            raise InputError("an object is named twice (known and new must differ)", source="config", field="new")
        unknown = [name for name in self.sequence if name not in names]
        if not self.sequence or unknown:
            raise InputError(f"names objects of known or new ({', '.join(names)})"
                             + (f", not '{unknown[0]}'" if unknown else ""), source="config", field="sequence")
        if self.family not in FAMILIES or self.family in POLYFLAP_FAMILIES:
            raise InputError(f"needs a push family for any object, not '{self.family}'", source="config",
                             field="family")
        for key, least in (("pushes_per_visit", 1), ("library_trials", 2), ("validation_trials", 2),
                           ("held_out_trials", 1), ("pool_trials", 2), ("candidates", 2), ("sessions", 1),
                           ("n_points", 2), ("popsize", 2), ("maxiter", 1)):
            if getattr(self, key) < least:
                raise InputError(f"must be at least {least}", source="config", field=key)
        if self.candidates > self.pool_trials:
            raise InputError(f"cannot offer more than the pool's {self.pool_trials} pushes", source="config",
                             field="candidates")
        if not 0.0 < self.false_creation_rate < 0.5:
            raise InputError("must be between 0 and 0.5", source="config", field="false_creation_rate")


@dataclass(frozen=True)
class TrackingSettings(RecordingSettings):
    """How recorded episodes are replayed through the trackers (the tracker paper's settings), and
    how the learned motion model's training pushes are simulated when no `model` is given."""

    trackers: tuple[str, ...] = ("static", "learned", "learned_sampling", "pure_prediction")
    filter: FilterParams = field(default_factory=FilterParams)
    lost_bound: float = 0.02  # m: E_t above this counts as lost
    rerun_episodes: Count = 1
    model: str = ""  # a joblib forward model (e.g. a push-exp run's models/*.joblib); "" learns one
    trust_model: bool = False  # load a `model` file Dexter did not write (unpickling can run any code)
    train_trials: Count = 90  # pushes (no camera) the learned motion model is fitted on when `model` is ""

    def validate(self) -> None:
        super().validate()
        _check_trackers(self.trackers)
        if self.lost_bound <= 0:
            raise InputError("must be positive", source="config", field="lost_bound")
        if self.train_trials < 2:
            raise InputError("must be at least 2", source="config", field="train_trials")
        if self.model and not Path(self.model).is_file():
            raise InputError("forward model file not found", source=self.model, field="model")
        if self.model and not self.trust_model:
            check_model_file(Path(self.model))


@dataclass(frozen=True)
class TrackConfig(TrackingSettings):
    """`track --from D`: D's camera episodes through every tracker."""


TRACK_SCENARIOS = ("accuracy", "occlusion", "occlusion_full", "blur", "occlusion_blur")  # `track-exp`'s


@dataclass(frozen=True)
class ScenarioSettings(RecordingSettings):
    """The tracker paper's scenarios, recorded with the camera: `pushes` accuracy pushes of
    `object`; `hard_pushes` per hard scenario: `occlusion` (the object partly behind the virtual
    occluder), `occlusion_full` (a panel passing before the camera hides all of it for
    `occlusion_seconds` from `occlusion_from` into the push), `blur` (`topple_object` toppling,
    filmed with motion blur) and `occlusion_blur` (both). `scenarios` chooses which run.
    """

    object: str = "box"
    topple_object: str = "tall_box"
    scenarios: tuple[str, ...] = TRACK_SCENARIOS
    pushes: Count = 20
    hard_pushes: Count = 10
    blur_subframes: Count = 4
    occlusion_from: Annotated[float, Range(ge=0, le=TRIAL_SECONDS)] = 3.0  # s into the push
    occlusion_seconds: Annotated[float, Range(gt=0, le=TRIAL_SECONDS)] = 1.5
    camera: CameraParams = field(default_factory=lambda: CameraParams(enabled=True))

    def validate(self) -> None:
        super().validate()
        for key in ("object", "topple_object"):
            load_object(getattr(self, key))
        for key in ("pushes", "hard_pushes", "blur_subframes"):
            if getattr(self, key) < 1:
                raise InputError("must be at least 1", source="config", field=key)
        unknown = [name for name in self.scenarios if name not in TRACK_SCENARIOS]
        if unknown or not self.scenarios:
            raise InputError(f"unknown scenario '{unknown[0] if unknown else ''}' (known: {', '.join(TRACK_SCENARIOS)})",
                             source="config", field="scenarios")
        if self.occlusion_from + self.occlusion_seconds > TRIAL_SECONDS:
            raise InputError(f"occlusion_from + occlusion_seconds must end within the {TRIAL_SECONDS:g}-s push",
                             source="config", field="occlusion_seconds")


@dataclass(frozen=True)
class TrackExpConfig(ScenarioSettings, TrackingSettings):
    """`track-exp`: the tracker paper's experiments on the scenarios it records with the camera,
    every tracker over every episode."""


@dataclass(frozen=True)
class TrackBootstrapConfig(ScenarioSettings):
    """`track-bootstrap`: the tracker learns its motion model from its own tracks of `film_pushes`
    filmed pushes of `object`, over `rounds` rounds, each tracking the scenarios (the first is
    also where the models' predictions are scored) with the latest model, the tracks smoothed
    over `smooth_seconds` before each model learns from them."""

    scenarios: tuple[str, ...] = ("accuracy", "occlusion_full")
    pushes: Count = 10
    film_pushes: Count = 30
    rounds: Count = 3
    smooth_seconds: Annotated[float, Range(ge=0, le=TRIAL_SECONDS)] = 1.0  # tracks are smoothed over this before learning
    filter: FilterParams = field(default_factory=FilterParams)
    lost_bound: float = 0.02  # m: E_t above this counts as lost

    def validate(self) -> None:
        super().validate()
        if self.film_pushes < 2:
            raise InputError("must be at least 2 (the learner needs pushes to learn from)", source="config",
                             field="film_pushes")
        if self.rounds < 1:
            raise InputError("must be at least 1", source="config", field="rounds")
        other = [name for name in self.scenarios if name in ("blur", "occlusion_blur")]
        if other:
            raise InputError(f"scenario '{other[0]}' pushes topple_object, whose motion the film of `object` does "
                             "not teach (choose among accuracy, occlusion, occlusion_full)", source="config",
                             field="scenarios")
        if self.lost_bound <= 0:
            raise InputError("must be positive", source="config", field="lost_bound")


def _check_trackers(trackers: tuple[str, ...]) -> None:
    from stages.track.tracking import TRACKERS

    if not trackers:
        raise InputError(f"needs at least one tracker (known: {', '.join(TRACKERS)})", source="config",
                         field="trackers")
    unknown = [name for name in trackers if name not in TRACKERS]
    if unknown:
        raise InputError(f"unknown tracker '{unknown[0]}' (known: {', '.join(TRACKERS)})", source="config",
                         field="trackers")


def _check_camera_fps(fps: int, key: str) -> None:
    """Camera frames fall on physics steps and recorded steps on camera frames."""
    if fps % 15 or 240 % fps:
        raise InputError("must be a multiple of 15 that divides 240 (15, 30, 60, 120, 240)", source="config",
                         field=key)


@dataclass(frozen=True)
class GraspSimConfig:
    """`grasp-sim`: balanced stable and unstable grasps of each object under each strategy.

    `per_class` stable and as many unstable grasps are recorded per object and strategy, drawn
    over `scales`; `strategies` empty means the papers' strategies for each object (the
    cylinder and the bottles from the top and the side, the box by the box strategy, the rest
    spherical). Each object's and strategy's grasps are split into `shards` stages that fan out
    over the runner; `max_attempts` bounds the tries per object and strategy when one class is rare,
    and a run stops with an error naming the object when `give_up_attempts` of them have not given
    one grasp of a class (a hand that cannot hold the object, or cannot fail to).
    """

    seed: NonNegativeInt = 0
    objects: tuple[str, ...] = ("hamburger_sauce", "bottle", "cylinder", "box", "sphere")
    strategies: tuple[str, ...] = ()
    scales: tuple[Positive, ...] = (0.75, 1.0, 1.25)
    per_class: Count = 50
    shards: Count = 2
    max_attempts: Count = 1000
    give_up_attempts: Count = 100
    rerun_grasps: Count = 2  # stable and as many unstable grasps shown per object and strategy
    world: GraspWorldParams = field(default_factory=GraspWorldParams)
    tactile: TactileParams = field(default_factory=TactileParams)
    shake: ShakeParams = field(default_factory=ShakeParams)
    setup: GraspSetup = field(default_factory=GraspSetup)

    def strategies_of(self, object: str) -> tuple[str, ...]:
        """The strategies `object` is grasped by in this run."""
        return self.strategies or paper_strategies(object)

    def per_class_of(self, object: str, strategy: str) -> int:
        """Stable grasps (and as many unstable) to record of `object` by `strategy`."""
        return self.per_class

    def validate(self) -> None:
        """Reject values no stage could use, naming the key; load every object once."""
        if not self.objects:
            raise InputError("needs at least one object", source="config", field="objects")
        for name in self.objects:
            grasp_object(name)
        unknown = [name for name in self.strategies if name not in STRATEGIES]
        if unknown:
            raise InputError(f"unknown grasp strategy '{unknown[0]}' (known: {', '.join(STRATEGIES)})",
                             source="config", field="strategies")
        for name in self.objects:
            for strategy in self.strategies_of(name):
                if strategy in EXPLORATIONS:
                    seeds_of(name, strategy)
        if self.shake.stable_level not in LEVELS[2:]:
            raise InputError(f"needs a level among {', '.join(LEVELS[2:])}", source="config",
                             field="shake.stable_level")
        if not self.scales:
            raise InputError("needs at least one scale", source="config", field="scales")
        for key in ("per_class", "shards", "give_up_attempts"):
            if getattr(self, key) < 1:
                raise InputError("must be at least 1", source="config", field=key)
        if self.max_attempts < 2 * self.per_class:
            raise InputError(f"must be at least 2 × per_class = {2 * self.per_class}", source="config",
                             field="max_attempts")
        for key, values in (("objects", self.objects), ("strategies", self.strategies)):
            if len(set(values)) < len(values):
                raise InputError("lists one twice", source="config", field=key)
        unknown = [name for name in self.setup.placements if name not in PLACEMENTS]
        if unknown or not self.setup.placements:
            raise InputError(f"needs placements among {', '.join(PLACEMENTS)}", source="config",
                             field="setup.placements")
        low, high = self.setup.standoff
        if not 0 <= low <= high:
            raise InputError("needs 0 <= low <= high (m)", source="config", field="setup.standoff")
        if self.world.sample_hz <= 0:
            raise InputError("must be positive", source="config", field="world.sample_hz")
        if not 0 < self.world.max_close_seconds < GRASP_WINDOW_NS / 1e9:
            raise InputError(f"must be positive and under a grasp's recording window of {GRASP_WINDOW_NS / 1e9:g} s",
                             source="config", field="world.max_close_seconds")


@dataclass(frozen=True)
class GraspExpConfig(GraspSimConfig):
    """`grasp-exp-objects`: stability classifiers on known objects, unknown ones and all together.

    The data are `per_class` stable and as many unstable grasps per object (the TRO paper's
    robot: 100 each, side grasps of nine objects), recorded as `grasp-sim` does, or a grasp
    run's recordings by `--from`. `features` empty means every feature set of each classifier.
    """

    objects: tuple[str, ...] = ("cylinder", "cone", "bottle", "shampoo", "pitcher", "hamburger_sauce", "detergent",
                                "coffee_pot", "box")
    strategies: tuple[str, ...] = ("side",)
    per_class: Count = 100
    max_attempts: Count = 2000
    folds: Count = 10
    experiments: tuple[str, ...] = ("known", "unknown", "all")
    classifiers: tuple[str, ...] = ("adaboost", "svm", "hmm_lr", "hmm_ergodic", "klr")
    features: tuple[str, ...] = ()
    hmm_states: Count = 0  # with hmm_mix, the HMM pairs' structure; 0: chosen by the lowest equal error rate
    hmm_mix: Count = 0
    # where the structure is chosen: in each training fold (`nested`, no test grasp helps), or once
    # over all the grasps (`all`, the papers' protocol, so the test folds help choose)
    hmm_selection: Literal["nested", "all"] = "nested"
    hmm_select_per_class: Count = 100  # grasps of each class the structure is chosen on
    sizes: tuple[Count, ...] = (50, 100, 150, 200)  # grasps per node in the samples experiment

    def validate(self) -> None:
        super().validate()
        from stages.grasp.evaluate import CLASSIFIERS, FEATURE_SETS, check_classifier
        from stages.grasp.splits import EXPERIMENTS

        unknown = [name for name in self.experiments if name not in EXPERIMENTS]
        if unknown or not self.experiments:
            raise InputError(f"needs experiments among {', '.join(EXPERIMENTS)}", source="config",
                             field="experiments")
        if not self.classifiers:
            raise InputError(f"needs a classifier (known: {', '.join(CLASSIFIERS)})", source="config",
                             field="classifiers")
        for classifier in self.classifiers:
            check_classifier(classifier, FEATURE_SETS.get(classifier, ("",))[0])
        if self.features and not any(f in FEATURE_SETS[c] for c in self.classifiers for f in self.features):
            raise InputError("no classifier takes these feature sets", source="config", field="features")
        if self.folds < 2:
            raise InputError("must be at least 2", source="config", field="folds")
        _check_per_class(self.per_class, self.folds, "per_class")
        if "unknown" in self.experiments and len(self.objects) < 2:
            raise InputError("the unknown experiment needs two objects or more", source="config", field="objects")
        if bool(self.hmm_states) != bool(self.hmm_mix):
            raise InputError("set both (at least 1 each) or neither (0: chosen by equal error rate)",
                             source="config", field="hmm_mix")
        if self.hmm_select_per_class < 5:
            raise InputError("must be at least 5", source="config", field="hmm_select_per_class")
        if "samples" in self.experiments:
            if not self.sizes or any(size % 2 for size in self.sizes):
                raise InputError("needs even sizes (half stable, half unstable)", source="config", field="sizes")
            _check_per_class(min(self.sizes) // 2, self.folds, "sizes")
            if max(self.sizes) > 2 * self.per_class:
                raise InputError(f"size {max(self.sizes)} needs per_class ≥ {max(self.sizes) // 2}", source="config",
                                 field="sizes")


def _check_per_class(count: int, folds: int, key: str) -> None:
    """Every training fold must hold two grasps of each class, for the classifiers' own inner folds."""
    if count < folds or count - math.ceil(count / folds) < 2:
        raise InputError(f"{count} grasps per class leave fewer than 2 of a class in a training fold of "
                         f"{folds}-fold cross-validation", source="config", field=key)


@dataclass(frozen=True)
class GraspKlrConfig(GraspExpConfig):
    """`grasp-exp-klr`: the IROS paper's experiments. Grasps explored about demonstrated ones on a
    detergent bottle and a coffee pot (standing and lying; Table I), and `edge_per_class` stable
    and as many unstable grasps along the top edge of a box (Section IV-B); a grasp is stable if
    the lift holds (the paper's robot only lifted). Classifiers are per object: pose is not shared
    across objects. The paper had 116 and 55 grasps of each class on the bottle and the pot."""

    objects: tuple[str, ...] = ("detergent", "coffee_pot", "box")
    strategies: tuple[str, ...] = ()
    scales: tuple[Positive, ...] = (1.0,)
    edge_per_class: Count = 25
    experiments: tuple[str, ...] = ("known",)
    classifiers: tuple[str, ...] = ("klr", "adaboost", "svm")
    shake: ShakeParams = field(default_factory=lambda: ShakeParams(stable_level="lifted"))

    def strategies_of(self, object: str) -> tuple[str, ...]:
        return self.strategies or (("edge",) if object == "box" else ("explore",))

    def per_class_of(self, object: str, strategy: str) -> int:
        return self.edge_per_class if strategy == "edge" else self.per_class

    def validate(self) -> None:
        super().validate()
        _check_per_class(self.edge_per_class, self.folds, "edge_per_class")


@dataclass(frozen=True)
class GraspSamplesConfig(GraspExpConfig):
    """`grasp-exp-samples`: rates against the number of grasps a classifier learns from (TRO
    Tables I and VI: 50 to 200 grasps of one object, each size cross-validated)."""

    objects: tuple[str, ...] = ("cylinder", "bottle")
    experiments: tuple[str, ...] = ("samples",)


@dataclass(frozen=True)
class GraspPrimitivesConfig(GraspExpConfig):
    """`grasp-exp-primitives`: classifiers trained on one primitive (the cylinder, the box, or
    both pooled) judge each natural object, beside that object's own cross-validation (TRO
    Tables III and VIII on the nine objects' side grasps; with the hierarchy's objects and
    strategies, Tables V and X)."""

    experiments: tuple[str, ...] = ("primitive",)


@dataclass(frozen=True)
class GraspHierarchyConfig(GraspExpConfig):
    """`grasp-exp-hierarchy`: the information hierarchy on simulated data (TRO Tables IV and IX,
    Fig. 11), and primitives judging natural objects (Tables V and X). The paper's five objects
    under a random approach (spherical) and their own strategies, at three scales. The paper drew 3000
    grasps of each class per object and approach; the default draws 100, as many as the real
    data set has per object (30 times fewer grasps: the simulation is the cost)."""

    objects: tuple[str, ...] = ("box", "cylinder", "sphere", "hamburger_sauce", "bottle")
    strategies: tuple[str, ...] = ()
    per_class: Count = 100
    experiments: tuple[str, ...] = ("hierarchy", "primitive")

    def strategies_of(self, object: str) -> tuple[str, ...]:
        """The random approach (levels 1 and 2) and the object's own strategies (level 3): the
        cylinder and the natural objects from the top and the side, the box by the box strategy,
        the sphere by its two preshapes."""
        return self.strategies or ("spherical",) + paper_strategies(object)


@dataclass(frozen=True)
class GraspClosedLoopConfig:
    """`grasp-closed-loop`: the box-decomposition planner with online stability assessment (ICRA
    paper; TRO Algorithms 1 and 2). The planner's hypotheses on the `calibration_objects` are
    executed `calibration_repeats` times each to calibrate the classifiers; on the held-out
    `objects` each hypothesis is judged analytically and executed `repeats` times (ICRA Table I),
    `repeated_grasps` of the first object's are executed `repeated_times` times (Table II), and
    each policy runs `trials` attempt sequences of at most `max_attempts` grasps. Objects are
    built-in names or mesh files."""

    seed: NonNegativeInt = 0
    calibration_objects: tuple[str, ...] = ("cylinder", "box", "bottle", "shampoo")
    objects: tuple[str, ...] = ("pitcher", "detergent")
    policies: tuple[str, ...] = tuple(POLICIES)
    calibration_repeats: Count = 2
    repeats: Count = 1
    repeated_grasps: Count = 5
    repeated_times: Count = 10
    trials: Trials = 50
    max_attempts: Count = 5
    preshape: str = "parallel"
    offsets: tuple[float, ...] = OFFSETS
    max_boxes: Count = 4
    max_hypotheses: Count = 0  # the first this many hypotheses of each object (0: all)
    hmm_states: Count = 3
    hmm_mix: Count = 2
    # ICRA Table III on the calibration grasps: left-to-right HMM pairs of these structures,
    # `icra_folds`-fold cross-validated and on one 75 / 25 split (0: no table)
    icra_folds: Count = 10
    icra_states: tuple[Count, ...] = (2, 3, 4, 5, 6)
    icra_mixtures: tuple[Count, ...] = (2, 3, 4, 5)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    thresholds: AnalyticThresholds = field(default_factory=AnalyticThresholds)
    world: GraspWorldParams = field(default_factory=GraspWorldParams)
    tactile: TactileParams = field(default_factory=TactileParams)
    shake: ShakeParams = field(default_factory=ShakeParams)
    setup: GraspSetup = field(default_factory=GraspSetup)

    def validate(self) -> None:
        """Reject values no stage could use, naming the key; load every object once."""
        for key in ("calibration_objects", "objects", "policies"):
            values = getattr(self, key)
            if not values:
                raise InputError("needs at least one", source="config", field=key)
            if len(set(values)) < len(values):
                raise InputError("lists one twice", source="config", field=key)
        shared = [name for name in self.objects if name in self.calibration_objects]
        if shared:
            raise InputError(f"'{shared[0]}' is also a calibration object: the tested objects must be held out",
                             source="config", field="objects")
        for name in self.calibration_objects + self.objects:
            grasp_object(name)
        unknown = [name for name in self.policies if name not in POLICIES]
        if unknown:
            raise InputError(f"unknown policy '{unknown[0]}' (known: {', '.join(POLICIES)})", source="config",
                             field="policies")
        if self.preshape not in PRESHAPES:
            raise InputError(f"unknown preshape '{self.preshape}' (known: {', '.join(PRESHAPES)})", source="config",
                             field="preshape")
        for key in ("calibration_repeats", "repeats", "repeated_times", "trials", "max_attempts", "max_boxes",
                    "hmm_states", "hmm_mix"):
            if getattr(self, key) < 1:
                raise InputError("must be at least 1", source="config", field=key)
        if self.icra_folds == 1:
            raise InputError("must be 0 (no table) or at least 2", source="config", field="icra_folds")
        for key in ("icra_states", "icra_mixtures"):
            if self.icra_folds and (not getattr(self, key) or min(getattr(self, key)) < 1):
                raise InputError("needs values of at least 1", source="config", field=key)
        if not self.offsets or min(self.offsets) < 0:
            raise InputError("needs offsets of at least 0 m", source="config", field="offsets")



SHARED_DATASETS = PROJECT_ROOT.parent / "shared" / "datasets"
"""The real data sets kept beside the project (`../shared/datasets/`), read in place, never copied."""


@dataclass(frozen=True)
class ImportMitPushConfig:
    """`import-mit-push`: the MIT pushing data set as push recordings and tables. `path` is the
    folder holding the data set folders (`train/`, `test_butter/`, …) and the shapes' `obj/`;
    empty, the shared copy beside the project (`../shared/datasets/mit-push-abs`). A file that
    cannot be read stops the import, unless `skip_bad`."""

    path: str = ""
    skip_bad: bool = False
    tip_radius: float = TIP_RADIUS

    def folder(self) -> Path:
        """The data set folder this config names."""
        return Path(self.path) if self.path else SHARED_DATASETS / "mit-push-abs"

    def validate(self) -> None:
        """Every push file readable (or skipped), every shape with its mesh; a missing folder says so."""
        if not self.tip_radius > 0:
            raise InputError("must be positive", source="config", field="tip_radius")
        _check_shared(self.path, self.folder())
        scan_mit_push(self.folder(), self.skip_bad)


@dataclass(frozen=True)
class ImportBts3Config:
    """`import-bts3`: the BTS3 grasp stability set (BioTac SP electrodes, palm down and palm side) as
    touch recordings and `tables/touch_grasps.parquet`. `path` is the folder of its CSV files; empty,
    the shared copy beside the project (`../shared/datasets/bts3`). A file that cannot be read, or
    that holds other counts of stable and slipped grasps than the published ones, stops the import,
    unless `skip_bad` (skip it) or, for the counts, `partial` (a part of the data set)."""

    path: str = ""
    skip_bad: bool = False
    partial: bool = False

    def folder(self) -> Path:
        """The data set folder this config names."""
        return Path(self.path) if self.path else SHARED_DATASETS / "bts3"

    def validate(self) -> None:
        """Every file readable (or skipped); a missing folder says so."""
        _check_shared(self.path, self.folder())
        scan_bts3(self.folder(), self.skip_bad, self.partial)


def _check_shared(path: str, folder: Path) -> None:
    """A missing shared data set folder is an error that says how to name another."""
    if not path and not folder.is_dir():
        raise InputError("the shared data sets are not beside the project: give the data set folder with "
                         "--set path=DIR", source=folder, field="path")


@dataclass(frozen=True)
class GraspRealConfig(ImportBts3Config):
    """`grasp-real`: the one-shot stability classifiers of the papers on the BTS3 grasps, under the
    data set authors' protocol (`stratified` 10-fold) and with whole objects held out (`objects`),
    palm down, palm side and both, on the raw electrodes and on per-sensor summaries."""

    protocols: tuple[str, ...] = PROTOCOLS
    orientations: tuple[str, ...] = TOUCH_ORIENTATIONS
    classifiers: tuple[str, ...] = TOUCH_CLASSIFIERS
    features: tuple[str, ...] = TOUCH_FEATURES
    folds: Count = 10
    seed: NonNegativeInt = 0

    def validate(self) -> None:
        """Known names in every list, at least two folds, and the files readable."""
        for key, known in (("protocols", PROTOCOLS), ("orientations", TOUCH_ORIENTATIONS),
                           ("classifiers", TOUCH_CLASSIFIERS), ("features", TOUCH_FEATURES)):
            values = getattr(self, key)
            unknown = [value for value in values if value not in known]
            if not values or unknown:
                raise InputError(f"needs some of {', '.join(known)}" + (f", not '{unknown[0]}'" if unknown else ""),
                                 source="config", field=key)
        if self.folds < 2:
            raise InputError("must be at least 2", source="config", field="folds")
        super().validate()


@dataclass(frozen=True)
class PushRealConfig(ImportMitPushConfig):
    """`push-real`: the forward models on the MIT pushes, resampled to `rate_hz`: `folds`-fold
    cross-validation over the pushes of `train_shapes`, and trained on all of them, tested on the
    pushes of `test_shapes` (shapes the training never saw)."""

    train_shapes: tuple[str, ...] = ("rect1", "ellip1", "ellip3")
    test_shapes: tuple[str, ...] = ("butter",)
    predictors: tuple[str, ...] = ("multi_expert", "single_expert", "regression", "gp", "physics", "static",
                                   "constant_velocity")
    folds: Count = 10
    tuning_pushes: NonNegativeInt = TUNING_PUSHES  # held-out training pushes of the experts' bandwidth search
    n_points: Count = 200
    rate_hz: float = SAMPLE_HZ
    seed: NonNegativeInt = 0

    def validate(self) -> None:
        """Known predictors, shapes the files have, no shape both trained and tested on."""
        unknown = [name for name in self.predictors if name not in PREDICTORS]
        if not self.predictors or unknown:
            raise InputError(f"needs some of {', '.join(PREDICTORS)}" + (f", not '{unknown[0]}'" if unknown else ""),
                             source="config", field="predictors")
        for key in ("folds", "n_points"):
            if getattr(self, key) < 2:
                raise InputError("must be at least 2", source="config", field=key)
        if not self.rate_hz > 0:
            raise InputError("must be positive", source="config", field="rate_hz")
        super().validate()
        shapes = {parse_name(path)["shape"] for path in scan_mit_push(self.folder(), self.skip_bad).pushes}
        for key in ("train_shapes", "test_shapes"):
            missing = [shape for shape in getattr(self, key) if shape not in shapes]
            if not getattr(self, key) or missing:
                raise InputError(f"needs shapes the files have ({', '.join(sorted(shapes))})"
                                 + (f", not '{missing[0]}'" if missing else ""), source="config", field=key)
        both = set(self.train_shapes) & set(self.test_shapes)
        if both:
            raise InputError(f"'{sorted(both)[0]}' is also a training shape: test shapes must be new",
                             source="config", field="test_shapes")
