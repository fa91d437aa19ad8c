"""Camera episodes read back from push recordings, for replay through the tracker.

A push recording with a camera (#3) holds, per trial, the calibration and camera pose once, a JPEG
frame per camera tick (30 Hz), and the finger's and the object's poses per step (15 Hz). The
tracker needs the finger at every frame: between steps it is interpolated linearly (the finger
moves at constant velocity within a step). The true poses stay at the steps, where they were
recorded, and errors are measured there.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from schemas.errors import InputError
from stages.common import se3
from stages.common.mcap_io import RecordingReader
from stages.track.observation import PinholeCamera

CAMERA_TOPICS = ("/camera/calibration", "/camera/image", "/tf")


@dataclass(frozen=True)
class CameraEpisode:
    """One recorded trial as the tracker replays it.

    Attributes:
        frame_times_ns: (F,) log times of the camera frames.
        finger: (F, 3) finger tip centre at each frame (interpolated between steps), m.
        step_frames: (S,) index of the frame at each recorded step.
        T_world_object_true: (S, 4, 4) ground truth at the steps.
        T_world_object_observed: (S, 4, 4) the noisy observed poses (the tracker starts from the first).
    """

    path: Path
    trial: int
    object: str
    camera: PinholeCamera
    frame_times_ns: np.ndarray
    finger: np.ndarray
    step_frames: np.ndarray
    T_world_object_true: np.ndarray
    T_world_object_observed: np.ndarray

    @property
    def frames_per_step(self) -> int:
        return int(round(np.median(np.diff(self.step_frames)))) if len(self.step_frames) > 1 else 1

    def images(self) -> Iterator[np.ndarray]:
        """The frames, decoded to BGR one at a time."""
        for data, _ in self.encoded_images():
            image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                raise InputError(f"trial {self.trial}: a camera frame does not decode as an image",
                                 source=self.path, field="/camera/image")
            yield image

    def encoded_images(self) -> Iterator[tuple[bytes, str]]:
        """The frames as recorded: compressed bytes and their format ("jpeg", "png")."""
        window = (int(self.frame_times_ns[0]), int(self.frame_times_ns[-1]) + 1)
        with RecordingReader(self.path) as reader:
            for _, _, message in reader.messages("/camera/image", *window):
                yield message.data, message.format


def camera_episodes(path: Path) -> list[CameraEpisode]:
    """Every trial of a recording, with its camera.

    Raises:
        InputError: the recording lacks a camera channel (naming it), or a trial has no frames.
    """
    path = Path(path)
    with RecordingReader(path) as reader:
        reader.require(CAMERA_TOPICS)
        windows = sorted((int(m["start_ns"]), int(m["end_ns"]), int(m["trial"]), m["object"])
                         for name, m in reader.metadata().items() if name.startswith("trial/"))
        episodes = []
        for start_ns, end_ns, trial, object_name in windows:
            episodes.append(_episode(reader, path, trial, object_name, start_ns, end_ns + 1))
    return episodes


def _episode(reader: RecordingReader, path: Path, trial: int, object_name: str, start_ns: int,
             end_ns: int) -> CameraEpisode:
    calibration = next(reader.messages("/camera/calibration", start_ns, end_ns), None)
    transform = next(reader.messages("/tf", start_ns, end_ns), None)
    times = np.array([t for t, _, _ in _headers(reader, "/camera/image", start_ns, end_ns)], dtype=np.int64)
    for topic, found in (("/camera/calibration", calibration), ("/tf", transform)):
        if found is None:
            raise InputError(f"trial {trial} has no message on this channel", source=path, field=topic)
    if len(times) == 0:
        raise InputError(f"trial {trial} has no camera frames", source=path, field="/camera/image")
    _, _, calibration = calibration
    _, _, transform = transform
    t, r = transform.translation, transform.rotation
    camera = PinholeCamera(np.reshape(np.asarray(calibration.K, dtype=float), (3, 3)),
                           se3.from_pos_quat([t.x, t.y, t.z], [r.x, r.y, r.z, r.w]),
                           int(calibration.width), int(calibration.height))
    step_times, _, finger, _ = reader.poses("/finger/pose", start_ns, end_ns)
    true_times, _, true_position, true_quat = reader.poses("/object/pose_true", start_ns, end_ns)
    _, _, observed_position, observed_quat = reader.poses("/object/pose", start_ns, end_ns)
    step_frames = np.searchsorted(times, true_times)
    if np.any(step_frames >= len(times)) or np.any(times[np.minimum(step_frames, len(times) - 1)] != true_times):
        raise InputError(f"trial {trial}: object poses are not recorded at camera frame times", source=path,
                         field="/object/pose_true")
    spacing = np.diff(step_frames)
    if len(step_frames) == 0 or step_frames[0] != 0 or (len(spacing) and np.any(spacing != spacing[0])):
        raise InputError(f"trial {trial}: steps must start at the first frame and recur every few frames",
                         source=path, field="/object/pose_true")
    if len(observed_position) != len(true_times) or len(step_times) != len(true_times):
        raise InputError(f"trial {trial}: {len(observed_position)} observed poses and {len(step_times)} finger "
                         f"poses for {len(true_times)} true ones", source=path, field="/object/pose")
    finger_at_frames = np.column_stack([np.interp(times, step_times, finger[:, i]) for i in range(3)])
    return CameraEpisode(path, trial, object_name, camera, times, finger_at_frames, step_frames,
                         se3.from_pos_quat(true_position, true_quat), se3.from_pos_quat(observed_position, observed_quat))


def _headers(reader: RecordingReader, topic: str, start_ns: int, end_ns: int):
    """The (log time, sequence) of a topic's messages; the payloads are decoded but dropped."""
    return ((t, s, None) for t, s, _ in reader.messages(topic, start_ns, end_ns))
