"""Stages `bootstrap[ROUND]`, `bootstrap-reference` and `bootstrap-summary`: the tracker teaching
its own motion model, with no ground truth (the tracker paper's intended next step).

Round 0 tracks a film of pushes with the static motion model and fits the product of experts on
the *tracked* poses (and the measured finger): all a robot with a camera would have. A particle
filter's estimate jitters from frame to frame by more than a push moves the object in a step, and a
learner of one-step motions learns that jitter; since a whole track is at hand, it is smoothed first
over `smooth_seconds` (Savitzky-Golay, quadratic, on positions and on quaternions kept in one
hemisphere and renormalised: fine for the few degrees a step turns). Round r ≥ 1
tracks the scenarios and the film again with that model as the motion model, and fits the next
model on the new tracks. For reference, the same learner fitted on the film's true poses tracks
the same scenarios (`ground_truth`). The truth is read only to score: E_t of the tracks, and each
model's open-loop E_av^norm on the test scenario's pushes.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.signal import savgol_filter

from schemas.errors import InputError
from stages.common import metrics, se3
from stages.common.figures import save_figure
from stages.common.intervals import paired_difference
from stages.common.model_files import load_model, save_model
from stages.common.parquet_io import read_table, write_table
from stages.common.rerun_log import Recording
from stages.push.evaluate import make_predictor
from stages.push.objects import load_object
from stages.push.predictor import PushPredictor
from stages.push.simulate import SAMPLE_HZ
from stages.push.trials import PushTrial, load_trials, poses_of
from stages.track.appearance import appearance_of
from stages.track.episodes import CameraEpisode, camera_episodes
from stages.track.particle_filter import FilterParams
from stages.track.replay import LOST_BOUND, pose_rows
from stages.track.rerun_views import log_episode
from stages.track.tracking import Track, step_errors, track_episode

LEARNER = "multi_expert"
FILM = "film"  # the data set and scenario name of the pushes the models learn from
EVALUATION_POINTS = 100  # surface points per push for the predictors' E_av^norm


def bootstrap_round(out_dir: Path, inputs: dict, *, round_number: int, rounds: int, scenarios: list[str],
                    finger_radius: float, smooth_seconds: float, filter_params: dict | None = None,
                    lost_bound: float = LOST_BOUND, seed: int = 0) -> dict:
    """Stage `bootstrap[ROUND]`: track the scenarios and the film with this round's motion model
    (static in round 0, else the model of `inputs["model"]`), and unless it is the last round fit
    the next model on the film's tracks.

    Writes `parts/bootstrap-rROUND.parquet` (bootstrap_episodes), `parts/bootstrap_poses-rROUND.parquet`
    (the first test episode's track, as tracker `round_ROUND`) and `models/bootstrap-rNEXT.joblib`.

    Args:
        inputs: `film` and `episodes-SCENARIO` (camera recordings), `push_steps` and `trials` (the
            film's tables, for its planned paths), and from round 1 on `model`.
    """
    predictor = load_model(inputs["model"][0], expected=PushPredictor) if round_number > 0 else None
    motion = "bootstrapped" if round_number > 0 else "static"
    params = FilterParams(**(filter_params or {}))
    rows, first, film_tracks = _track_scenarios(inputs, scenarios, predictor, params, seed, lost_bound,
                                                round_number, motion)
    summary = {"round": round_number, "motion_model": motion,
               **{f"E_mean {s} (mm)": mean_mm(rows, s) for s in [*scenarios, FILM]}}
    if round_number < rounds:
        trials = tracked_trials(film_tracks, _film_trials(inputs), smooth_seconds)
        model = make_predictor(LEARNER, finger_radius).fit(trials)
        save_model(model, out_dir / "models" / f"bootstrap-r{round_number + 1}.joblib")
        summary["next model trained on"] = f"{len(trials)} tracked pushes"
    _write_parts(out_dir, f"r{round_number}", rows, first)
    return summary


def bootstrap_reference(out_dir: Path, inputs: dict, *, scenarios: list[str], finger_radius: float,
                        filter_params: dict | None = None, lost_bound: float = LOST_BOUND, seed: int = 0) -> dict:
    """Stage `bootstrap-reference`: the same learner fitted on the film's *true* poses, and the
    scenarios tracked with it; `models/bootstrap-ground_truth.joblib` and its parts."""
    trials = [replace(t, T_world_object=t.T_world_object_true) for t in _film_trials(inputs)]
    model = make_predictor(LEARNER, finger_radius).fit(trials)
    save_model(model, out_dir / "models" / "bootstrap-ground_truth.joblib")
    rows, first, _ = _track_scenarios(inputs, scenarios, model, FilterParams(**(filter_params or {})), seed,
                                      lost_bound, 0, "ground_truth", film=False)
    _write_parts(out_dir, "ground_truth", rows, first)
    return {"trained on": f"{len(trials)} true push trajectories",
            **{f"E_mean {s} (mm)": mean_mm(rows, s) for s in scenarios}}


def summarise_bootstrap(out_dir: Path, inputs: dict, *, test_scenario: str) -> dict:
    """Stage `bootstrap-summary`: `tables/bootstrap_results.parquet` (per round, scenario and motion
    model, with the paired difference to static and each model's E_av^norm against the truth on
    the test scenario's pushes), `tables/bootstrap_episodes.parquet`, `figures/bootstrap.png` and
    `rerun/bootstrap.rrd` (the first test episode, every round's track side by side).

    Args:
        inputs: `episodes` and `poses` (the rounds' parts), `models` (every bootstrapped model and
            the reference), `push_steps` and `trials` (tables holding the test scenario's pushes),
            `test_episodes` (the test scenario's recordings, for the Rerun view).
    """
    episodes = pd.concat([read_table(p, "bootstrap_episodes") for p in sorted(inputs["episodes"])], ignore_index=True)
    test = load_trials(read_table(inputs["push_steps"][0], "push_steps"), _dataset(inputs, test_scenario))
    predictor_errors = {_model_key(path): _open_loop_error(load_model(path, expected=PushPredictor), test)
                        for path in inputs["models"]}
    results = bootstrap_table(episodes, predictor_errors)
    write_table(episodes, out_dir / "tables" / "bootstrap_episodes.parquet", "bootstrap_episodes")
    write_table(results, out_dir / "tables" / "bootstrap_results.parquet", "bootstrap_results")
    plot_bootstrap(results, out_dir / "figures" / "bootstrap.png", test_scenario)
    poses = pd.concat([read_table(p, "track_poses") for p in sorted(inputs["poses"])], ignore_index=True)
    _log_rounds(out_dir / "rerun" / "bootstrap.rrd", inputs["test_episodes"], poses)
    best = results[(results["motion_model"] == "bootstrapped") & (results["scenario"] == test_scenario)]
    return {"rows": len(results),
            **{f"E_av_norm {key}": round(value, 3) for key, value in predictor_errors.items()},
            **{f"round {r.round} {r.scenario} vs static (mm)": round(1000 * r.vs_static, 1) for r in best.itertuples()}}


def bootstrap_table(episodes: pd.DataFrame, predictor_errors: dict[str, float]) -> pd.DataFrame:
    """Per round, scenario and motion model: means over episodes, the paired difference of E_mean
    to the static tracker on the same episodes, and the model's E_av^norm (keyed as
    `_model_key` names them: `r1`, `r2`, … and `ground_truth`)."""
    static = episodes[episodes["motion_model"] == "static"].set_index(["scenario", "episode"])["E_mean"]
    model_of = {"static": None, "ground_truth": "ground_truth"}  # else the round's model, `rR`
    rows = []
    for (round_, scenario, motion), group in episodes.groupby(["round", "scenario", "motion_model"], sort=True):
        model = model_of.get(motion, f"r{round_}")
        row = {"round": int(round_), "scenario": scenario, "motion_model": motion, "episodes": len(group),
               "E_mean": float(group["E_mean"].mean()), "E_mean_std": float(group["E_mean"].std(ddof=0)),
               "lost_fraction": float(group["lost_fraction"].mean()),
               "predictor_E_av_norm": predictor_errors.get(model, np.nan) if model else np.nan}
        paired = static.reindex(pd.MultiIndex.from_arrays([group["scenario"], group["episode"]]))
        if motion != "static" and paired.notna().all() and len(group) > 1:
            versus = paired_difference(group["E_mean"].to_numpy(), paired.to_numpy())
            row.update(vs_static=versus["difference"], vs_static_low=versus["low"], vs_static_high=versus["high"],
                       vs_static_p=versus["p_value"])
        rows.append(row)
    return pd.DataFrame(rows).reindex(columns=["round", "scenario", "motion_model", "episodes", "E_mean",
                                               "E_mean_std", "lost_fraction", "predictor_E_av_norm", "vs_static",
                                               "vs_static_low", "vs_static_high", "vs_static_p"])


def tracked_trials(tracks: list[tuple[CameraEpisode, Track]], trials: list[PushTrial],
                   smooth_seconds: float = 0.0) -> list[PushTrial]:
    """The film's pushes as the tracker saw them: its poses at the recorded steps (smoothed over
    `smooth_seconds`, 0: as tracked), in place of the observed and the true ones alike, so no
    truth can reach the learner."""
    by_trial = {t.trial: t for t in trials}
    result = []
    for episode, track in tracks:
        if episode.trial not in by_trial:
            raise InputError(f"episode {episode.trial} has no row in the film's trials table", source=FILM,
                             field="trial")
        trial = by_trial[episode.trial]
        poses = smooth_poses(track.poses[episode.step_frames], round(smooth_seconds * SAMPLE_HZ))
        if len(poses) != len(trial.T_world_object):
            raise InputError(f"episode {episode.trial}: {len(poses)} recorded steps in the recording, "
                             f"{len(trial.T_world_object)} in push_steps", source=FILM, field="step")
        result.append(replace(trial, T_world_object=poses, T_world_object_true=poses))
    return result


def smooth_poses(T: np.ndarray, window: int) -> np.ndarray:
    """(T, 4, 4) poses smoothed by a quadratic Savitzky-Golay filter over `window` steps (made odd,
    at most the track's length); fewer than 3 steps: unchanged."""
    window = min(window, len(T))
    window -= 1 - window % 2
    if window < 3:
        return T
    position, quat = se3.to_pos_quat(T)
    quat = quat * np.sign(np.sum(quat * quat[:1], axis=1, keepdims=True) + 1e-12)
    position = savgol_filter(position, window, 2, axis=0)
    quat = savgol_filter(quat, window, 2, axis=0)
    return se3.from_pos_quat(position, quat / np.linalg.norm(quat, axis=1, keepdims=True))


def plot_bootstrap(results: pd.DataFrame, path: Path, test_scenario: str) -> None:
    """Tracking error per scenario and the predictor's error against the round; static and the
    ground-truth model as flat references."""
    figure, (track_axis, model_axis) = plt.subplots(1, 2, figsize=(9.0, 3.4), dpi=120)
    learned = results[results["motion_model"] == "bootstrapped"]
    for index, (scenario, rows) in enumerate(results[results["scenario"] != FILM].groupby("scenario", sort=False)):
        color = f"C{index}"
        boot = learned[learned["scenario"] == scenario]
        track_axis.plot(boot["round"], 1000 * boot["E_mean"], "o-", color=color, label=f"{scenario}: bootstrapped")
        for motion, style in (("static", ":"), ("ground_truth", "--")):
            reference = rows[rows["motion_model"] == motion]["E_mean"]
            if len(reference):
                track_axis.axhline(1000 * reference.iloc[0], color=color, linestyle=style, linewidth=1,
                                   label=f"{scenario}: {motion}")
    track_axis.set_xlabel("round")
    track_axis.set_ylabel("mean E_t (mm)")
    track_axis.set_title("tracking error", fontsize=9)
    track_axis.legend(fontsize=6)
    per_round = learned.drop_duplicates("round")
    model_axis.plot(per_round["round"], per_round["predictor_E_av_norm"], "o-", color="C0", label="bootstrapped")
    truth = results.loc[results["motion_model"] == "ground_truth", "predictor_E_av_norm"]
    if len(truth):
        model_axis.axhline(truth.iloc[0], color="black", linestyle="--", linewidth=1, label="ground_truth")
    model_axis.set_xlabel("round")
    model_axis.set_ylabel("E_av^norm")
    model_axis.set_title(f"predictor against the truth ({test_scenario} pushes)", fontsize=9)
    model_axis.legend(fontsize=7)
    figure.suptitle("track-bootstrap: learning from the tracker's own tracks", fontsize=10)
    save_figure(figure, path)


def mean_mm(rows: list[dict], scenario: str) -> float:
    """The scenario's mean E_mean over its rows, mm."""
    values = [r["E_mean"] for r in rows if r["scenario"] == scenario]
    return round(1000 * float(np.mean(values)), 1) if values else float("nan")


def _track_scenarios(inputs: dict, scenarios: list[str], predictor: PushPredictor | None, params: FilterParams,
                     seed: int, lost_bound: float, round_: int, motion: str, film: bool = True):
    """Every episode of the scenarios (and of the film) tracked with one motion model: the rows,
    the first test episode's (episode, track) and the film's (episode, track) pairs."""
    tracker = "static" if predictor is None else "learned"
    rows, first, film_tracks = [], None, []
    names = [*scenarios, *([FILM] if film else [])]
    for scenario in names:
        paths = inputs[FILM] if scenario == FILM else inputs[f"episodes-{scenario}"]
        for episode in (e for path in sorted(paths) for e in camera_episodes(path)):
            model = load_object(episode.object)
            appearance = appearance_of(model)
            track = track_episode(episode, model, appearance, tracker, predictor, params, seed=seed + episode.trial)
            errors = step_errors(episode, track, appearance.surface_points)
            rows.append({"round": round_, "scenario": scenario, "motion_model": motion, "episode": episode.trial,
                         "E_mean": float(errors.mean()), "lost_fraction": float(np.mean(errors > lost_bound))})
            if first is None and scenario == scenarios[0]:
                first = (episode, track, errors)
            if scenario == FILM:
                film_tracks.append((episode, track))
    return rows, first, film_tracks


def _write_parts(out_dir: Path, tag: str, rows: list[dict], first) -> None:
    episode, track, errors = first
    label = rows[0]["motion_model"] if tag == "ground_truth" else f"round_{tag[1:]}"
    write_table(pd.DataFrame(rows), out_dir / "parts" / f"bootstrap-{tag}.parquet", "bootstrap_episodes")
    write_table(pose_rows(episode, rows[0]["scenario"], label, track, errors),
                out_dir / "parts" / f"bootstrap_poses-{tag}.parquet", "track_poses")


def _film_trials(inputs: dict) -> list[PushTrial]:
    return load_trials(read_table(inputs["push_steps"][0], "push_steps"), _dataset(inputs, FILM))


def _dataset(inputs: dict, name: str) -> pd.DataFrame:
    trials = read_table(inputs["trials"][0], "trials")
    chosen = trials[trials["dataset"] == name]
    if chosen.empty:
        raise InputError(f"no pushes of data set '{name}'", source=inputs["trials"][0], field="dataset")
    return chosen


def _model_key(path: Path) -> str:
    """`r1` for models/bootstrap-r1.joblib, `ground_truth` for the reference."""
    return Path(path).name.removesuffix(".joblib").removeprefix("bootstrap-")


def _open_loop_error(model: PushPredictor, trials: list[PushTrial]) -> float:
    """Mean E_av^norm of the model's open-loop predictions along the planned finger paths."""
    errors = []
    for trial in trials:
        predicted = model.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
        points = trial.model.sample_points(EVALUATION_POINTS, np.random.default_rng(0))
        errors.append(metrics.trajectory_errors(predicted, trial.T_world_object_true, points)["E_av_norm"])
    return float(np.mean(errors))


def _log_rounds(path: Path, test_episodes: list[Path], poses: pd.DataFrame) -> None:
    """The first test episode with every round's track (and the reference's) side by side."""
    episode = next(e for p in sorted(test_episodes) for e in camera_episodes(p))
    tracks = {}
    for name, rows in poses[poses["episode"] == episode.trial].groupby("tracker", sort=False):
        rows = rows.sort_values("frame")
        tracks[name] = Track(poses_of(rows, "pose"), rows["confidence"].to_numpy(), rows["visual"].to_numpy(), [], 0.0)
    with Recording(path, "dexter", "track-bootstrap") as rec:
        log_episode(rec, episode, load_object(episode.object), tracks)
