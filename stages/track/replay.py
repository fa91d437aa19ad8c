"""Stages `track[SCENARIO]` and `track-summary`: recorded camera episodes replayed through the trackers.

`track[SCENARIO]` reads the camera and finger channels of recorded episodes (no simulation) and
runs every tracker over every episode: the particle filter with each motion model, and pure
prediction. It writes its parts; `track-summary` gathers the parts of all scenarios into the
tables `track_poses`, `track_results` (per episode) and `track_summary` (per scenario and
tracker, the tracker paper's comparisons), and the figures.

A frame counts as lost when E_t, the mean displacement of the object's surface points from the
truth (Eq. 14), exceeds `lost_bound` (default 2 cm: a tenth of the box's length, where the drawn
wireframe visibly leaves the object).
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import asdict
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from schemas.errors import InputError
from schemas.tables import pose_columns
from stages.common import se3
from stages.common.figures import save_figure
from stages.common.model_files import load_model
from stages.common.parquet_io import read_table, write_table
from stages.common.rerun_log import Recording
from stages.push.objects import load_object
from stages.push.predictor import PushPredictor
from stages.track.appearance import appearance_of
from stages.track.episodes import camera_episodes
from stages.track.particle_filter import FilterParams
from stages.track.rerun_views import COLORS, log_episode
from stages.track.tracking import TRACKERS, step_errors, track_episode

LOST_BOUND = 0.02  # m


def track_scenario(out_dir: Path, inputs: dict, *, experiment: str, scenario: str, trackers: list[str],
                   filter_params: dict | None = None, lost_bound: float = LOST_BOUND, seed: int = 0,
                   rerun_episodes: int = 1, blueprint: dict | None = None, trust_model: bool = False) -> dict:
    """Stage `track[SCENARIO]`: every tracker over every camera episode of `inputs["episodes"]`.

    Writes `parts/track_poses-SCENARIO.parquet`, `parts/track_results-SCENARIO.parquet` and, with
    `rerun_episodes`, `rerun/track-SCENARIO.rrd` (the first episodes, every tracker).

    Args:
        inputs: `episodes` (MCAP recordings with a camera) and, for the learned trackers,
            `predictor` (one joblib forward model).
        trackers: names among static, learned, learned_sampling, pure_prediction.
        filter_params: `FilterParams` fields (particles, cue, confidence_threshold, ...).
        seed: the filters' random stream (each episode and tracker its own, from this).
        trust_model: load a forward model file Dexter did not write (`model_files.load_model`).
    """
    unknown = sorted(set(trackers) - set(TRACKERS))
    if unknown:
        raise InputError(f"unknown trackers {unknown} (known: {', '.join(TRACKERS)})", source="config",
                         field="trackers")
    params = FilterParams(**(filter_params or {}))
    predictor = _predictor(inputs.get("predictor", []), trust_model)
    if "learned_sampling" in trackers and predictor is not None and not hasattr(predictor, "sample_steps"):
        raise InputError(f"learned_sampling draws from an expert predictor's density; "
                         f"{type(predictor).__name__} has none (drop it from trackers, or use a "
                         "multi_expert or single_expert model)", source=inputs["predictor"][0], field="trackers")
    episodes = [episode for path in sorted(inputs["episodes"]) for episode in camera_episodes(path)]
    if not episodes:
        raise InputError("no camera episodes to track", source="episodes")
    if blueprint is not None:  # the image view shows the first episode's camera
        blueprint = {**blueprint, "image_origin": f"world/trial_{episodes[0].trial:04d}/camera"}
    poses, results = [], []
    recording = Recording(out_dir / "rerun" / f"track-{scenario}.rrd", "dexter", f"track-{experiment}-{scenario}",
                          blueprint=blueprint) if rerun_episodes else nullcontext()
    with recording as rec:
        for index, episode in enumerate(episodes):
            model = load_object(episode.object)
            appearance = appearance_of(model)
            shown = rec is not None and index < rerun_episodes
            tracks = {}
            for number, tracker in enumerate(trackers):
                track = track_episode(episode, model, appearance, tracker, predictor, params,
                                      seed=seed + 1000 * episode.trial + number, keep_particles=shown)
                errors = step_errors(episode, track, appearance.surface_points)
                results.append({"experiment": experiment, "scenario": scenario, "motion_model": tracker,
                                "episode": episode.trial, "frames": len(track.poses),
                                "E_mean": float(errors.mean()), "E_max": float(errors.max()),
                                "lost_fraction": float(np.mean(errors > lost_bound)), "fps": track.fps,
                                "visual_fraction": float(np.mean(track.visual[1:])) if len(track.visual) > 1 else 1.0,
                                "blind_seconds": blind_seconds(track.visual, episode.frame_times_ns)})
                poses.append(pose_rows(episode, scenario, tracker, track, errors))
                tracks[tracker] = track
            if shown:
                log_episode(rec, episode, model, tracks)
    table = pd.DataFrame(results)
    write_table(pd.concat(poses, ignore_index=True), out_dir / "parts" / f"track_poses-{scenario}.parquet",
                "track_poses")
    write_table(table, out_dir / "parts" / f"track_results-{scenario}.parquet", "track_results")
    return {"episodes": len(episodes), **{f"E_mean {name} (mm)": round(1000 * float(group["E_mean"].mean()), 1)
                                          for name, group in table.groupby("motion_model", sort=False)},
            "filter": {key: value for key, value in asdict(params).items() if key in ("particles", "cue")}}


def summarise_track(out_dir: Path, inputs: dict, *, experiment: str) -> dict:
    """Stage `track-summary`: the scenarios' parts gathered into the tables and figures."""
    poses = pd.concat([read_table(path, "track_poses") for path in sorted(inputs["poses"])], ignore_index=True)
    results = pd.concat([read_table(path, "track_results") for path in sorted(inputs["results"])], ignore_index=True)
    summary = summarise(results)
    tables = out_dir / "tables"
    write_table(poses, tables / "track_poses.parquet", "track_poses")
    write_table(results, tables / "track_results.parquet", "track_results")
    write_table(summary, tables / "track_summary.parquet", "track_summary")
    plot_accuracy(summary, out_dir / "figures" / "track_accuracy.png", experiment)
    plot_errors_over_time(poses, out_dir / "figures" / "track_errors.png", experiment)
    return {"rows": len(summary),
            **{f"{row.scenario}/{row.motion_model}": f"E {1000 * row.E_mean:.1f} mm, lost {row.lost_fraction:.0%}"
               for row in summary.itertuples()}}


def blind_seconds(visual: np.ndarray, frame_times_ns: np.ndarray) -> float:
    """The longest run of frames the image was not used in, from the last frame with it to the
    first frame with it again (or the episode's end), s."""
    longest, since, previous = 0.0, None, frame_times_ns[0]
    for used, t in zip(visual, frame_times_ns):
        if not used and since is None:
            since = previous
        elif used and since is not None:
            longest, since = max(longest, (t - since) / 1e9), None
        previous = t
    if since is not None:
        longest = max(longest, (frame_times_ns[-1] - since) / 1e9)
    return float(longest)


def summarise(results: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, scenario and tracker: means over episodes (E_max and blind_seconds: the largest).

    `E_mean_kept` averages only the episodes the static tracker never lost: the paper compares
    accuracy with and without prediction on those pushes alone (Section VI-A).
    """
    keys = ["experiment", "scenario", "motion_model"]
    grouped = results.groupby(keys, sort=False)
    table = grouped[["E_mean", "lost_fraction", "fps", "visual_fraction"]].mean()
    table["E_max"] = grouped["E_max"].max()
    table["blind_seconds"] = grouped["blind_seconds"].max()
    table["E_mean_std"] = grouped["E_mean"].std(ddof=0)
    table["episodes"] = grouped.size()
    static = results[results["motion_model"] == "static"]
    kept = static.loc[static["lost_fraction"] == 0.0, ["experiment", "scenario", "episode"]]
    on_kept = results.merge(kept, on=["experiment", "scenario", "episode"]).groupby(keys, sort=False)
    table["E_mean_kept"] = on_kept["E_mean"].mean()
    table["episodes_kept"] = on_kept.size()
    table["episodes_kept"] = table["episodes_kept"].fillna(0).astype(int)
    return table.reset_index()


def plot_accuracy(summary: pd.DataFrame, path: Path, title: str) -> None:
    """Mean E_t per scenario and tracker with its spread over episodes (the paper's Fig. 5)."""
    scenarios = list(dict.fromkeys(summary["scenario"]))
    trackers = list(dict.fromkeys(summary["motion_model"]))
    figure, axis = plt.subplots(figsize=(1.8 + 1.6 * len(scenarios), 3.4), dpi=120)
    width = 0.8 / max(len(trackers), 1)
    for i, tracker in enumerate(trackers):
        rows = summary[summary["motion_model"] == tracker].set_index("scenario").reindex(scenarios)
        axis.bar(np.arange(len(scenarios)) + (i - (len(trackers) - 1) / 2) * width, 1000 * rows["E_mean"],
                 width, yerr=1000 * rows["E_mean_std"], capsize=3, label=tracker,
                 color=COLORS.get(tracker), edgecolor="black", linewidth=0.5)
    axis.set_xticks(np.arange(len(scenarios)), scenarios)
    axis.set_ylabel("mean E_t (mm)")
    axis.set_yscale("log")
    _finish(figure, axis, f"{title}: tracking error (spread over episodes)", path)


def plot_errors_over_time(poses: pd.DataFrame, path: Path, title: str) -> None:
    """E_t over the first episode of each scenario, one line per tracker."""
    recorded = poses[poses["error"].notna()]
    first = recorded.groupby("scenario", sort=False)["episode"].min()
    figure, axes = plt.subplots(1, len(first), figsize=(4.2 * len(first), 3.2), dpi=120, squeeze=False)
    for axis, (scenario, episode) in zip(axes[0], first.items()):
        rows = recorded[(recorded["scenario"] == scenario) & (recorded["episode"] == episode)]
        for tracker, line in rows.groupby("tracker", sort=False):
            axis.plot(line["time"], 1000 * line["error"], label=tracker, color=COLORS.get(tracker))
        axis.set_yscale("log")
        axis.set_xlabel("time (s)")
        axis.set_title(f"{scenario}, episode {episode}", fontsize=9)
    axes[0][0].set_ylabel("E_t (mm)")
    _finish(figure, axes[0][-1], f"{title}: error over time", path)


def pose_rows(episode, scenario: str, tracker: str, track, errors: np.ndarray) -> pd.DataFrame:
    """The `track_poses` rows of one track: per frame its pose, confidence and whether the image
    was used, and E_t at the frames of recorded steps."""
    position, quat = se3.to_pos_quat(track.poses)
    frame_error = np.full(len(track.poses), np.nan)
    frame_error[episode.step_frames] = errors
    rows = pd.DataFrame({"scenario": scenario, "episode": episode.trial, "frame": np.arange(len(track.poses)),
                         "time": (episode.frame_times_ns - episode.frame_times_ns[0]) / 1e9, "tracker": tracker})
    rows[pose_columns("pose")] = np.column_stack([position, quat])
    rows["confidence"] = track.confidence
    rows["visual"] = track.visual
    rows["error"] = frame_error
    return rows


def _predictor(paths: list[Path], trust: bool):
    return load_model(paths[0], trust, expected=PushPredictor) if paths else None


def _finish(figure, axis, title: str, path: Path) -> None:
    axis.legend(fontsize=8)
    figure.suptitle(title, fontsize=10)
    save_figure(figure, path)
