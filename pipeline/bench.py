"""`dexter bench`: the performance figures of DESIGN.md, printed as figures and ratios.

Benchmarks call the stage functions directly (no Prefect), so they measure the science code; the
two-worker figures run the same work in two processes, as the Dask runner's workers would.
"""

from __future__ import annotations

import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path

import numpy as np

from schemas.errors import InputError
from stages.common import metrics
from stages.common.atomic import AtomicFile
from stages.common.intervals import half_width, paired_difference
from stages.common.parquet_io import read_table
from stages.grasp.extract import extract_grasps
from stages.grasp.simulate import simulate_grasps
from stages.push.camera import CameraParams
from stages.push.experts import ExpertPredictor, bandwidth_likelihoods
from stages.push.extract import extract_push
from stages.push.noise import NoiseParams
from stages.push.objects import load_object
from stages.push.plans import TRIAL_SECONDS
from stages.push.simulate import simulate_batch
from stages.push.trials import PushTrial, load_trials
from stages.push.world import WorldParams


def _simulate(trials: list[int], object: str, renderer: str | None) -> float:
    """Simulate `trials` into a scratch folder, filmed by `renderer` (None: no camera); returns
    the seconds it took."""
    camera = CameraParams(enabled=renderer is not None, renderer=renderer or "composite")
    with tempfile.TemporaryDirectory(prefix="dexter-bench-") as scratch:
        started = time.perf_counter()
        simulate_batch(Path(scratch), {}, batch=trials[0], trials=trials, object=object, family="random", seed=0,
                       world=asdict(WorldParams()), noise=asdict(NoiseParams()), camera=asdict(camera))
        return time.perf_counter() - started


def bench_push_sim(trials: int = 8, camera_trials: int = 1, object: str = "polyflap") -> list[dict]:
    """Trials per second and real-time factor, without the camera and with the 640x480 camera under
    each renderer (`tiny` renders whole frames, `composite` the moving bodies over a cached
    table), on 1 and 2 workers; camera rows give their speed against `tiny`'s.

    Both runs simulate the same 2·N trials: one worker all of them, two workers half each (in
    worker processes started before the clock runs). Times are the best of interleaved repeats,
    since a shared machine's noise only ever adds time.
    """
    rows = []
    for renderer, count, repeats in ((None, trials, 3), ("tiny", camera_trials, 1), ("composite", camera_trials, 1)):
        if count < 1:
            continue
        every = list(range(2 * count))
        ones, twos = [], []
        with ProcessPoolExecutor(max_workers=2) as pool:
            list(pool.map(time.sleep, [0.1, 0.1]))  # both workers up before timing
            for _ in range(repeats):  # interleaved, so a slow spell of the machine hits both alike
                ones.append(_simulate(every, object, renderer))
                twos.append(_timed_pair(pool, every, object, renderer))
        one, two = min(ones), min(twos)
        rows.append({"camera": f"640x480 {renderer}" if renderer else "off", "trials": len(every),
                     "trials/s (1 worker)": len(every) / one, "x real time (1 worker)": len(every) * TRIAL_SECONDS / one,
                     "trials/s (2 workers)": len(every) / two, "speed-up (2 vs 1)": one / two})
    tiny = next((row["trials/s (1 worker)"] for row in rows if row["camera"].endswith("tiny")), None)
    for row in rows:
        row["x tiny (1 worker)"] = row["trials/s (1 worker)"] / tiny if tiny and row["camera"] != "off" else "—"
    return rows


def _timed_pair(pool: ProcessPoolExecutor, trials: list[int], object: str, renderer: str | None) -> float:
    started = time.perf_counter()
    list(pool.map(_simulate, [trials[0::2], trials[1::2]], [object] * 2, [renderer] * 2))
    return time.perf_counter() - started


DE_BUDGETS = ((2, 3), (2, 5), (2, 10), (4, 5), (4, 10), (8, 10), (8, 20))  # (population per dimension, generations)


def bench_push_poe(poe_trials: int = 900, from_dir: Path | None = None, object: str = "polyflap",
                   test_pushes: int = 20) -> list[dict]:
    """Seconds per open-loop 150-step trajectory of the expert predictors (budget: ≤ 1 s at 900
    trials), and the product of experts' accuracy against differential evolution's budget.

    Learns from the tables of `from_dir` (any push run), or from `poe_trials` pushes simulated now
    on two workers; `test_pushes` held-out pushes are predicted along their planned paths, timed
    and scored (E_av^norm against the truth), at the default budget and at each of `DE_BUDGETS`
    (the population is `popsize` × 6 members), for both expert predictors. Each budget's error is
    also given as its paired difference to the default's on the same pushes (95 % interval,
    Wilcoxon p): the knee of that curve is the budget to choose.
    """
    trials = _training_pushes(from_dir, poe_trials, object)
    if len(trials) < test_pushes + 2:
        raise InputError(f"{len(trials)} pushes leave fewer than 2 to learn from beside {test_pushes} test pushes",
                         source=from_dir or "bench", field="--poe-test-pushes")
    train, test = trials[:-test_pushes], trials[-test_pushes:]
    points = [t.model.sample_points(100, np.random.default_rng(0)) for t in test]
    steps = len(test[0].finger) - 1
    rows = []
    for name, experts in (("single_expert", ("global",)), ("multi_expert", ("global", "local", "shape"))):
        started = time.perf_counter()
        predictor = ExpertPredictor(experts=experts).fit(train)
        fitted = time.perf_counter() - started
        default = (predictor.popsize, predictor.maxiter)
        budgets = [default] + [b for b in DE_BUDGETS if b != default]
        errors = {}
        for popsize, maxiter in budgets:
            predictor.set_params(popsize=popsize, maxiter=maxiter)
            started = time.perf_counter()
            predicted = [predictor.predict_trajectory(t.model, t.T_world_object[0], t.planned_finger) for t in test]
            per_push = (time.perf_counter() - started) / len(test)
            errors[popsize, maxiter] = np.array([metrics.trajectory_errors(p, t.T_world_object_true, x)["E_av_norm"]
                                                 for p, t, x in zip(predicted, test, points)])
            versus = paired_difference(errors[popsize, maxiter], errors[default])
            rows.append({"predictor": name, "popsize": popsize, "maxiter": maxiter, "training trials": len(train),
                         "fit s": fitted, "E_av_norm": float(np.mean(errors[popsize, maxiter])),
                         "± 95 %": half_width(errors[popsize, maxiter]),
                         "vs default": f"{versus['difference']:+.3f} [{versus['low']:+.3f}, {versus['high']:+.3f}]",
                         "p": versus["p_value"], "s per push": per_push, "ms per step": 1000.0 * per_push / steps,
                         "x budget (1 s)": per_push / 1.0})
    return rows


def bench_kde_bandwidth(bandwidth_trials: int = 90, from_dir: Path | None = None,
                        object: str = "polyflap") -> list[dict]:
    """Held-out log-likelihood of the experts' fixed bandwidths against ×0.5 and ×2 (grouped 5-fold)."""
    return bandwidth_likelihoods(_training_pushes(from_dir, bandwidth_trials, object))


def bench_track_fps(particles: tuple[int, ...] = (50, 100, 200, 400), train_trials: int = 30,
                    object: str = "box") -> list[dict]:
    """Frames per second of the tracker on one core at 640×480 (budget: ≥ 30 fps with 100
    particles), static, learned and learned_sampling motion (a draw per particle, conditioned on
    its pose), as the particle count grows.

    One camera push of `object` is recorded now; the learned model is a product of experts fitted
    on `train_trials` pushes simulated now. JPEG decoding is not counted (a camera delivers frames).
    """
    from stages.track.appearance import appearance_of
    from stages.track.episodes import camera_episodes
    from stages.track.particle_filter import FilterParams
    from stages.track.tracking import track_episode

    predictor = ExpertPredictor().fit(_training_pushes(None, train_trials, object))
    with tempfile.TemporaryDirectory(prefix="dexter-bench-") as scratch:
        simulate_batch(Path(scratch), {}, batch=0, trials=[0], object=object, family="random", seed=0,
                       world=asdict(WorldParams()), noise=asdict(NoiseParams()),
                       camera=asdict(CameraParams(enabled=True)))
        (episode,) = camera_episodes(Path(scratch) / "episodes" / "batch-0000.mcap")
        model = load_object(object)
        appearance = appearance_of(model)
        rows = []
        for tracker in ("static", "learned", "learned_sampling"):
            for count in particles:
                track = track_episode(episode, model, appearance, tracker, predictor, FilterParams(particles=count))
                rows.append({"tracker": tracker, "particles": count, "width x height":
                             f"{episode.camera.width}x{episode.camera.height}", "frames": len(track.poses) - 1,
                             "fps": track.fps, "ms per frame": 1000.0 / track.fps,
                             "x budget (30 fps)": track.fps / 30.0})
    return rows


def _training_pushes(from_dir: Path | None, count: int, object: str) -> list[PushTrial]:
    """The training pushes of a run's tables (its `train` data set if it has one), or `count`
    random pushes of `object` simulated now."""
    with tempfile.TemporaryDirectory(prefix="dexter-bench-") as scratch:
        tables = Path(from_dir) / "tables" if from_dir else _simulated_tables(Path(scratch), count, object)
        trials = read_table(tables / "trials.parquet", "trials")
        if "train" in set(trials["dataset"]):
            trials = trials[trials["dataset"] == "train"]
        return load_trials(read_table(tables / "push_steps.parquet", "push_steps"), trials)


def _simulated_tables(folder: Path, count: int, object: str) -> Path:
    """Simulate `count` pushes in two processes and extract their tables under `folder`."""
    halves = [list(range(0, count, 2)), list(range(1, count, 2))]
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_simulate_into, [folder] * 2, halves, [object] * 2))
    extract_push(folder, {"episodes": sorted((folder / "episodes").glob("*.mcap"))}, camera_trials=0)
    return folder / "tables"


def _simulate_into(folder: Path, trials: list[int], object: str) -> None:
    simulate_batch(folder, {}, batch=trials[0], trials=trials, object=object, family="random", seed=0,
                   world=asdict(WorldParams()), noise=asdict(NoiseParams()))


def _simulate_grasps(shards: list[int], attempts: int, object: str, strategy: str, contact: str) -> float:
    """`attempts` grasp attempts per shard into a scratch folder (every one made: the classes are
    never full), the pads reading by `contact`; returns the seconds it took."""
    with tempfile.TemporaryDirectory(prefix="dexter-bench-") as scratch:
        started = time.perf_counter()
        for shard in shards:
            simulate_grasps(Path(scratch), {}, object=object, strategy=strategy, scales=[0.75, 1.0, 1.25],
                            shard=shard, stable=attempts, unstable=attempts, max_attempts=attempts, seed=0,
                            world={}, tactile={"contact": contact}, shake={}, setup={})
        return time.perf_counter() - started


def bench_grasp_sim(grasp_attempts: int = 10, object: str = "cylinder", strategy: str = "side") -> list[dict]:
    """Simulated grasps per second (approach, closing, recording, the physical test) on 1 and 2
    workers, with the pads' area contact (the default) and with pybullet's contact points; the
    papers' RobWorkSim took about 2 s per grasp on a quad-core.

    Both runs make the same 2·N attempts: one worker all of them, two workers half each.
    """
    rows = []
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(time.sleep, [0.1, 0.1]))  # both workers up before timing
        for contact in ("area", "point"):
            one = _simulate_grasps([0, 1], grasp_attempts, object, strategy, contact)
            started = time.perf_counter()
            list(pool.map(_simulate_grasps, [[0], [1]], [grasp_attempts] * 2, [object] * 2, [strategy] * 2,
                          [contact] * 2))
            two = time.perf_counter() - started
            total = 2 * grasp_attempts
            rows.append({"grasps": total, "object": object, "strategy": strategy, "contact": contact,
                         "s per grasp (1 worker)": one / total, "grasps/s (1 worker)": total / one,
                         "grasps/s (2 workers)": total / two, "speed-up (2 vs 1)": one / two})
    return rows


def bench_grasp_classify(from_dir: Path | None = None, per_class: int = 20) -> list[dict]:
    """Training time and time per judged grasp of each stability classifier (budgets: < 10 ms
    one-shot, < 50 ms HMM), on the grasps of `from_dir` (a grasp-sim run) or on `per_class` stable
    and unstable cylinder side grasps simulated now; 80 % train, 20 % test, stratified."""
    from sklearn.model_selection import train_test_split

    from stages.grasp.evaluate import CLASSIFIERS, FEATURE_SETS, fit_and_score
    from stages.grasp.features import grasp_data

    def load(folder: Path):
        tables = folder / "tables"
        return grasp_data(read_table(tables / "grasp_sequences.parquet", "grasp_sequences"),
                          read_table(tables / "grasps.parquet", "grasps"), source=str(tables))

    if from_dir is not None:
        data = load(from_dir)
    else:
        with tempfile.TemporaryDirectory(prefix="dexter-bench-") as scratch:
            folder = Path(scratch)
            simulate_grasps(folder, {}, object="cylinder", strategy="side", scales=[0.75, 1.0, 1.25], shard=0,
                            stable=per_class, unstable=per_class, max_attempts=20 * per_class, seed=0, world={},
                            tactile={}, shake={}, setup={})
            extract_grasps(folder, {"episodes": sorted((folder / "episodes").glob("grasps-*.mcap"))}, rerun_grasps=0)
            data = load(folder)
    index = np.arange(len(data.labels))
    train, _ = train_test_split(index, test_size=0.2, stratify=data.labels, random_state=0)
    in_train = np.isin(index, train)
    rows = []
    for name in CLASSIFIERS:
        result = fit_and_score(name, FEATURE_SETS[name][0], data.subset(in_train), data.subset(~in_train))
        budget = 50.0 if name.startswith("hmm") else 10.0
        rows.append({"classifier": name, "features": FEATURE_SETS[name][0], "train grasps": result["n_train"],
                     "train s": result["train_seconds"], "ms per grasp": result["classify_ms"],
                     "x budget": result["classify_ms"] / budget, "rate": result["rate"]})
    return rows


def bench_grasp_plan(objects: tuple[str, ...] = ("cylinder", "box", "pitcher", "detergent"),
                     plan_attempts: int = 3) -> list[dict]:
    """The planner's time per object (box decomposition, hypotheses) and the time of one attempt
    of operation mode: the analytic check on the nominal object and one executed grasp (approach,
    closing, the physical test) in a world with the execution's uncertainties, on one core.

    `plan_attempts` hypotheses, spread over the object's plan, are judged and executed; the
    stability judgement itself is `grasp-classify`'s figure.
    """
    from stages.grasp.episode import resting_pose
    from stages.grasp.execution import analytic_grasp, draw_truth, executed_grasp
    from stages.grasp.objects import grasp_object
    from stages.grasp.planner import object_boxes, plan_hypotheses
    from stages.grasp.tactile import TactileParams
    from stages.grasp.world import GraspWorld, GraspWorldParams

    rows = []
    for name in objects:
        model = grasp_object(name)
        T = resting_pose(model, "standing")
        started = time.perf_counter()
        boxes = object_boxes(model)
        decomposed = time.perf_counter() - started
        started = time.perf_counter()
        hypotheses = plan_hypotheses(boxes, T)
        planned = time.perf_counter() - started
        chosen = [hypotheses[i] for i in np.linspace(0, len(hypotheses) - 1, plan_attempts).round().astype(int)]
        rng = np.random.default_rng(0)
        with GraspWorld(model, GraspWorldParams(), TactileParams()) as world:
            started = time.perf_counter()
            for hypothesis in chosen:
                analytic_grasp(world, hypothesis, T)
            analytic = (time.perf_counter() - started) / len(chosen)
            started = time.perf_counter()
            for hypothesis in chosen:
                T_true, _ = draw_truth(T, GraspWorldParams(), rng)
                executed_grasp(world, hypothesis, T_true, rng)
            executed = (time.perf_counter() - started) / len(chosen)
        rows.append({"object": name, "mesh faces": len(model.mesh()[1]), "boxes": len(boxes),
                     "hypotheses": len(hypotheses), "decompose ms": 1000.0 * decomposed,
                     "hypotheses ms": 1000.0 * planned, "analytic s": analytic, "executed s": executed,
                     "s per attempt": analytic + executed})
    return rows


BENCHMARKS = {"push-sim": bench_push_sim, "push-poe": bench_push_poe, "kde-bandwidth": bench_kde_bandwidth,
              "track-fps": bench_track_fps, "grasp-sim": bench_grasp_sim, "grasp-classify": bench_grasp_classify,
              "grasp-plan": bench_grasp_plan}


SPEED = {"push-sim": "trials/s (1 worker)", "push-poe": "s per push", "track-fps": "fps",
         "grasp-sim": "grasps/s (1 worker)"}  # the figure `against` compares, per benchmark


def save_rows(path: Path, figures: dict[str, list[dict]]) -> None:
    """Write the benchmarks' rows as JSON (atomically), for a later run to compare `against`."""
    with AtomicFile(path) as out:
        out.file.write(json.dumps(figures, indent=1, default=float).encode())


def load_saved(path: Path) -> dict[str, list[dict]]:
    """Figures `save_rows` wrote, read before any benchmark runs so that a bad file fails at once."""
    try:
        saved = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise InputError(f"cannot read saved figures ({error})", source=path, field="--against") from None
    if not isinstance(saved, dict):
        raise InputError("saved figures must map benchmark names to rows", source=path, field="--against")
    return saved


def against(name: str, rows: list[dict], saved: dict[str, list[dict]]) -> list[dict]:
    """The rows with their speed figure beside the same row's figure in saved figures (its text and
    integer columns must match) and the ratio now/then; rows the saved run lacks are left as they are."""
    column = SPEED.get(name)
    if column is None or not saved.get(name):
        return rows

    def key(row: dict) -> tuple:
        return tuple((k, v) for k, v in row.items() if isinstance(v, (str, int)) and not isinstance(v, bool))

    before = {key(row): row.get(column) for row in saved[name]}
    result = []
    for row in rows:
        then = before.get(key(row))
        if isinstance(then, (int, float)) and then > 0:
            row = {**row, f"{column} before": float(then), "x before": row[column] / then}
        result.append(row)
    return result


def print_rows(name: str, rows: list[dict]) -> None:
    """Print a benchmark's rows as an aligned table."""
    print(f"# {name}")
    columns = list(rows[0])
    cells = [[f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    for row in cells:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths)))
