"""Replayed episodes in Rerun, as the tracker paper draws them.

Per episode: the camera frames with each tracker's projected wireframe over them (ground truth
white, tracking with prediction green, without prediction red, pure prediction blue, as in the
paper's Figs. 4–8; the sampling variant yellow) and the projected particle cloud of each filter;
in 3-D the same wireframes and particle clouds; and each filter's confidence c over time.
"""

from __future__ import annotations

import numpy as np

from stages.common import se3
from stages.common.mesh import feature_edges
from stages.common.rerun_log import Recording
from stages.push.objects import ObjectModel
from stages.track.episodes import CameraEpisode
from stages.track.observation import project
from stages.track.tracking import Track

COLORS = {"truth": (1.0, 1.0, 1.0), "learned": (0.1, 0.9, 0.2), "static": (0.95, 0.15, 0.15),
          "pure_prediction": (0.2, 0.4, 1.0), "learned_sampling": (1.0, 0.85, 0.1)}


def log_episode(rec: Recording, episode: CameraEpisode, model: ObjectModel, tracks: dict[str, Track]) -> None:
    """Log one episode's frames, wireframes, particles and confidences under `world/trial_N`."""
    root = f"world/trial_{episode.trial:04d}"
    camera = f"{root}/camera"
    start_ns = episode.frame_times_ns[0]
    rec.set_time(0, 0.0)
    rec.pose(camera, *se3.to_pos_quat(episode.camera.T_world_camera))
    rec.pinhole(camera, episode.camera.K, episode.camera.width, episode.camera.height)
    vertices, faces = model.mesh()
    ends = vertices[feature_edges(vertices, faces)]  # (E, 2, 3)
    truth = _frame_truth(episode)
    for name in ("truth", *tracks):
        rec.wireframe(f"{root}/{name}", vertices, faces, color=COLORS.get(name))
    for name in tracks:
        rec.series_style(f"metrics/trial_{episode.trial:04d}/confidence/{name}", name, _rgb(COLORS.get(name)))
    for frame, (data, format_) in enumerate(episode.encoded_images()):
        rec.set_time(frame, (episode.frame_times_ns[frame] - start_ns) / 1e9)
        rec.encoded_image(f"{camera}/image", data, f"image/{format_}")
        poses = {"truth": truth[frame], **{name: track.poses[frame] for name, track in tracks.items()}}
        for name, T in poses.items():
            if T is None:
                continue
            rec.pose(f"{root}/{name}", *se3.to_pos_quat(T))
            uv, depth = project(episode.camera, T[None], ends.reshape(-1, 3))
            shown = (depth.reshape(-1, 2) > 0).all(axis=1)
            rec.segments_2d(f"{camera}/{name}", uv.reshape(-1, 2, 2)[shown], color=_rgb(COLORS.get(name)))
        for name, track in tracks.items():
            if track.particles:
                cloud = track.particles[frame][:, :3, 3]
                rec.points(f"{root}/{name}_particles", cloud, color=_rgb(COLORS.get(name)), radii=0.002)
                uv, _ = project(episode.camera, np.eye(4)[None], cloud)
                rec.points_2d(f"{camera}/{name}_particles", uv[0], color=_rgb(COLORS.get(name)))
            if track.confidence.any():
                rec.scalar(f"metrics/trial_{episode.trial:04d}/confidence/{name}", track.confidence[frame])


def _frame_truth(episode: CameraEpisode) -> list[np.ndarray | None]:
    """The true pose at the frames where it was recorded, None between."""
    truth: list[np.ndarray | None] = [None] * len(episode.frame_times_ns)
    for index, frame in enumerate(episode.step_frames):
        truth[frame] = episode.T_world_object_true[index]
    return truth


def _rgb(color: tuple[float, float, float] | None) -> tuple[int, int, int] | None:
    return None if color is None else tuple(int(round(255 * c)) for c in color)
