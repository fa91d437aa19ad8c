"""The project's only door to Rerun: recordings, blueprints and .rrd checks.

Every Rerun call in Dexter goes through this module, because ``rerun-sdk`` is
pinned to 0.41.0 and its API changes between minor versions. Keeping the calls
in one place means an upgrade touches one file, and the project conventions
below are enforced here instead of being re-invented in every stage.

Conventions:
    * Two timelines on every temporal sample: ``step`` (sequence, the row
      index of the matching table) and ``time`` (duration, seconds since the
      start of the episode), so a recording lines up with the tables it was
      made from. Wall-clock ``log_time`` is switched off: it would only make
      recordings of the same data differ.
    * Entity paths (no leading slash when logging):
        - ``world``            the 3D scene, z up, metres.
        - ``world/object``     the manipulated object: shape logged once
                               (static), pose logged every step.
        - ``world/finger``     the pusher / fingertip, same scheme.
        - ``world/...``        anything else in the scene (targets, paths).
        - ``camera``           pinhole intrinsics, OpenCV convention
                               (x right, y down, z forward).
        - ``camera/image``     the camera's BGR frames.
        - ``metrics/<name>``   scalar time series (errors, losses, forces).
        - ``log``              text events.
    * Quaternions are ``(x, y, z, w)``, as in PyBullet and SciPy.
    * Colours are RGB or RGBA, ``uint8`` 0-255.

Example::

    with Recording(out / "push.rrd", "dexter", "push-sim-ep0",
                   blueprint=spatial_and_series_blueprint()) as rec:
        rec.box("world/object", half_sizes=(0.05, 0.05, 0.02), color=(200, 80, 40))
        for step, (t, pos, quat) in enumerate(poses):
            rec.set_time(step, t)
            rec.pose("world/object", pos, quat)
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Self, TypeVar, cast

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.chunk
from numpy.typing import ArrayLike

from stages.common.atomic import temporary_beside
from stages.common.mesh import feature_edges

STEP_TIMELINE = "step"
"""Sequence timeline: the row index of the table a sample comes from."""

TIME_TIMELINE = "time"
"""Duration timeline: seconds since the start of the episode."""

Blueprint = rrb.Blueprint
"""Re-exported so callers can annotate blueprints without importing Rerun."""

_Method = TypeVar("_Method", bound=Callable[..., Any])


def _strict(method: _Method) -> _Method:
    """Make Rerun raise on misuse inside ``method`` instead of warning.

    By default Rerun turns bad input (a ``(N, 2)`` array where ``(N, 3)`` is
    expected, a 3-element quaternion) into a warning and drops the data, which
    would leave silent holes in a recording. Rerun's strict mode is a global
    switch; this scopes it to our own calls so no other state is changed.
    """

    @functools.wraps(method)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with rr.error_utils.catch_and_log_exceptions(context=method.__qualname__, strict=True):
            return method(*args, **kwargs)

    return cast(_Method, wrapper)


class Recording:
    """One .rrd file, written without a viewer, that appears only if complete.

    Use it as a context manager. On entry the data is streamed into a hidden
    temporary file beside ``path`` (Rerun's ``save()`` must be called before
    anything is logged and writes continuously); on a clean exit the stream is
    closed, which writes the RRD footer, and the file is renamed onto ``path``
    atomically. If the block raises, the temporary file is deleted and an
    existing file at ``path`` is left untouched, so a reader never sees half a
    recording.

    Each instance owns its own ``rr.RecordingStream`` and passes it explicitly
    to every call (the global recording is never used), so several recordings
    can be written from one process or thread at the same time.

    Args:
        path: where the finished .rrd goes; parent directories are created.
        app_id: Rerun application id; recordings with the same id share
            a viewer blueprint.
        recording_id: identifies this recording, e.g. ``"push-sim-ep3"``.
        blueprint: default viewer layout stored in the file: a blueprint, or the keyword
            arguments of ``spatial_and_series_blueprint`` (what ``dashboards.blueprints``
            declares per flow, and what a stage receives as a plain parameter).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        app_id: str,
        recording_id: str,
        blueprint: Blueprint | dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.app_id = app_id
        self.recording_id = recording_id
        self._blueprint = spatial_and_series_blueprint(**blueprint) if isinstance(blueprint, dict) else blueprint
        self._stream: rr.RecordingStream | None = None
        self._tmp_path: Path | None = None
        self._time_set = False

    def __enter__(self) -> Self:
        if self._stream is not None:
            raise RuntimeError(f"recording {self.path} is already open")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # A unique hidden name beside `path`, so os.replace stays on one
        # filesystem; Rerun creates the file (with the usual permissions).
        self._tmp_path = temporary_beside(self.path)
        try:
            stream = rr.RecordingStream(self.app_id, recording_id=self.recording_id)
            stream.set_log_time_enabled(False)
            stream.save(self._tmp_path, default_blueprint=self._blueprint)
        except BaseException:
            self._tmp_path.unlink(missing_ok=True)
            self._tmp_path = None
            raise
        self._stream = stream
        self._time_set = False
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        stream, tmp_path = self._stream, self._tmp_path
        self._stream = self._tmp_path = None
        if stream is None or tmp_path is None:
            return
        try:
            # flush() drains the batcher; only disconnect() writes the footer
            # and closes the file, and `rerun rrd verify` rejects a file
            # without a footer.
            stream.flush()
            stream.disconnect()
        except BaseException:
            tmp_path.unlink(missing_ok=True)
            raise
        if exc_type is None:
            os.replace(tmp_path, self.path)
        else:
            tmp_path.unlink(missing_ok=True)

    def _open_stream(self) -> rr.RecordingStream:
        if self._stream is None:
            raise RuntimeError(f"recording {self.path} is not open; use it as a context manager")
        return self._stream

    def _log(self, entity: str, archetype: rr.AsComponents, *, static: bool) -> None:
        stream = self._open_stream()
        if not static and not self._time_set:
            raise RuntimeError(
                f"{entity}: call set_time(step, time_s) before logging temporal data, "
                "so every sample carries both timelines"
            )
        stream.log(entity, archetype, static=static)

    def set_time(self, step: int, time_s: float) -> None:
        """Set both timelines for every sample logged after this call.

        The two are set together, never one alone, so no sample can end up on
        only one timeline.

        Args:
            step: row index in the source table (``step`` timeline).
            time_s: seconds since the episode start (``time`` timeline).
        """
        stream = self._open_stream()
        stream.set_time(STEP_TIMELINE, sequence=int(step))
        stream.set_time(TIME_TIMELINE, duration=float(time_s))
        self._time_set = True

    @_strict
    def pose(self, entity: str, position: ArrayLike, quat_xyzw: ArrayLike) -> None:
        """Place ``entity`` (and everything under it) in its parent's frame.

        Args:
            entity: e.g. ``"world/object"``; shapes logged on the same entity
                move with it.
            position: translation ``(x, y, z)`` in metres.
            quat_xyzw: unit quaternion ``(x, y, z, w)``.
        """
        self._log(
            entity,
            rr.Transform3D(translation=position, quaternion=rr.Quaternion(xyzw=quat_xyzw)),
            static=False,
        )

    @_strict
    def frame(self, entity: str, position: ArrayLike, quat_xyzw: ArrayLike, axis_length: float,
              static: bool = True) -> None:
        """Place ``entity`` like ``pose`` and draw its frame as three arrows (x red, y green, z blue):
        a planned gripper pose, say, which is better seen as axes than as a point.

        Args:
            axis_length: the arrows' length, in metres.
            static: False to log it at the current time instead.
        """
        transform = rr.Transform3D(translation=position, quaternion=rr.Quaternion(xyzw=quat_xyzw))
        self._log(entity, transform, static=static)
        self._log(entity, rr.TransformAxes3D(axis_length), static=static)

    @_strict
    def pose_series(self, entity: str, steps: ArrayLike, times_s: ArrayLike, positions: ArrayLike,
                    quats_xyzw: ArrayLike) -> None:
        """Log a whole trajectory of poses of ``entity`` in one call, one row per step.

        Columnar sending is what keeps a 90-trial recording to a second instead of a minute.

        Args:
            steps: ``(T,)`` step indices; times_s: ``(T,)`` seconds; positions: ``(T, 3)`` metres;
            quats_xyzw: ``(T, 4)``.
        """
        stream = self._open_stream()
        rr.send_columns(entity, indexes=self._time_columns(steps, times_s),
                        columns=rr.Transform3D.columns(translation=np.asarray(positions, dtype=float),
                                                       quaternion=np.asarray(quats_xyzw, dtype=float)),
                        recording=stream)

    @_strict
    def point_series(self, entity: str, steps: ArrayLike, times_s: ArrayLike, points: ArrayLike,
                     color: ArrayLike | None = None, radius: float | None = None) -> None:
        """Log one moving point of ``entity`` per step, in one call; colour and radius are static."""
        stream = self._open_stream()
        rr.send_columns(entity, indexes=self._time_columns(steps, times_s),
                        columns=rr.Points3D.columns(positions=np.asarray(points, dtype=float)), recording=stream)
        if color is not None or radius is not None:
            stream.log(entity, rr.Points3D.from_fields(colors=color, radii=radius), static=True)

    @staticmethod
    def _time_columns(steps: ArrayLike, times_s: ArrayLike) -> list:
        return [rr.TimeColumn(STEP_TIMELINE, sequence=np.asarray(steps, dtype=np.int64)),
                rr.TimeColumn(TIME_TIMELINE, duration=np.asarray(times_s, dtype=float))]

    @_strict
    def box(self, entity: str, half_sizes: ArrayLike, color: ArrayLike, static: bool = True) -> None:
        """Log a box centred on the entity's origin, oriented with its frame.

        Static by default: an object's shape does not change, its pose does
        (see ``pose``).

        Args:
            entity: e.g. ``"world/object"``.
            half_sizes: ``(hx, hy, hz)`` in metres.
            color: RGB or RGBA, 0-255.
            static: False to log it at the current time instead.
        """
        self._log(entity, rr.Boxes3D(half_sizes=[half_sizes], colors=[color]), static=static)

    @_strict
    def mesh(
        self,
        entity: str,
        vertices: ArrayLike,
        faces: ArrayLike,
        color: ArrayLike | None = None,
        static: bool = True,
    ) -> None:
        """Log a triangle mesh in the entity's frame, e.g. an object model.

        Args:
            entity: e.g. ``"world/object"``.
            vertices: ``(N, 3)`` positions in metres.
            faces: ``(M, 3)`` vertex indices per triangle.
            color: one RGB or RGBA colour for the whole mesh; None lets the
                viewer choose.
            static: False to log it at the current time instead.
        """
        self._log(
            entity,
            rr.Mesh3D(
                vertex_positions=np.asarray(vertices, dtype=np.float32),
                triangle_indices=np.asarray(faces, dtype=np.uint32),
                albedo_factor=color,
            ),
            static=static,
        )

    @_strict
    def wireframe(self, entity: str, vertices: ArrayLike, faces: ArrayLike, color: ArrayLike | None = None) -> None:
        """Log the edges of a triangle mesh as static line segments (the paper's wire-frame views).

        Edges shared by two coplanar triangles (a box face's diagonal) are left out.
        """
        vertices, faces = np.asarray(vertices, dtype=float), np.asarray(faces)
        segments = vertices[feature_edges(vertices, faces)]
        self._log(entity, rr.LineStrips3D(segments, colors=color, radii=0.001), static=True)

    @_strict
    def points(
        self,
        entity: str,
        points: ArrayLike,
        color: ArrayLike | None = None,
        radii: ArrayLike | float | None = None,
        static: bool = False,
    ) -> None:
        """Log a 3D point cloud, e.g. contact points or tracked features.

        Args:
            entity: e.g. ``"world/contacts"``.
            points: ``(N, 3)`` positions in metres.
            color: one colour for all points or ``(N, 3|4)`` per point.
            radii: one radius or ``(N,)`` radii, in metres.
            static: True for points that never change, e.g. a target set.
        """
        self._log(entity, rr.Points3D(points, colors=color, radii=radii), static=static)

    @_strict
    def line_strip(
        self,
        entity: str,
        points: ArrayLike,
        color: ArrayLike | None = None,
        static: bool = False,
    ) -> None:
        """Log one polyline, e.g. a planned or travelled path.

        Args:
            entity: e.g. ``"world/finger/path"``.
            points: ``(N, 3)`` vertices in order, in metres.
            color: RGB or RGBA, 0-255.
            static: True for a path that never changes.
        """
        self._log(entity, rr.LineStrips3D([points], colors=color), static=static)

    @_strict
    def segments_2d(self, entity: str, segments: ArrayLike, color: ArrayLike | None = None,
                    radius: float = 1.0) -> None:
        """Log line segments drawn over an image, e.g. a model's projected wireframe.

        Args:
            entity: under the pinhole entity whose image they overlay, e.g. ``"camera/truth"``.
            segments: ``(N, 2, 2)`` pixel coordinates of each segment's two ends.
            color: RGB or RGBA, 0-255 or 0-1 floats.
            radius: half the line width, pixels.
        """
        self._log(entity, rr.LineStrips2D(np.asarray(segments, dtype=float), colors=color,
                                          radii=rr.Radius.ui_points(radius)), static=False)

    @_strict
    def points_2d(self, entity: str, points: ArrayLike, color: ArrayLike | None = None, radius: float = 1.5) -> None:
        """Log pixel positions over an image, e.g. a particle cloud's projected centres."""
        self._log(entity, rr.Points2D(np.asarray(points, dtype=float), colors=color,
                                      radii=rr.Radius.ui_points(radius)), static=False)

    @_strict
    def bar_chart(self, entity: str, values: ArrayLike, color: ArrayLike | None = None) -> None:
        """Log one bar chart at the current time, e.g. a tactile sensor's electrodes.

        Args:
            values: ``(N,)`` bar heights.
            color: RGB or RGBA, 0-255.
        """
        self._log(entity, rr.BarChart(np.asarray(values, dtype=float), color=color), static=False)

    @_strict
    def scalar(self, entity: str, value: float) -> None:
        """Log one sample of a time series at the current step and time.

        Args:
            entity: e.g. ``"metrics/position_error"``.
            value: the sample.
        """
        self._log(entity, rr.Scalars(float(value)), static=False)

    @_strict
    def series_style(self, entity: str, name: str, color: ArrayLike | None = None) -> None:
        """Name (and colour) a time series once, for the plot legend.

        Args:
            entity: the series' entity, e.g. ``"metrics/position_error"``.
            name: legend label.
            color: RGB or RGBA, 0-255; None lets the viewer choose.
        """
        self._log(entity, rr.SeriesLines(names=name, colors=color), static=True)

    @_strict
    def image(self, entity: str, image_bgr_uint8: np.ndarray) -> None:
        """Log a camera frame as OpenCV gives it.

        The BGR channel order is passed to Rerun as the image's colour model,
        so the viewer shows true colours without copying the frame.

        Args:
            entity: e.g. ``"camera/image"``, under the pinhole entity.
            image_bgr_uint8: ``(H, W, 3)`` BGR or ``(H, W)`` grey, ``uint8``.

        Raises:
            ValueError: if the array is not one of those shapes and dtype.
        """
        frame = np.asarray(image_bgr_uint8)
        if frame.dtype != np.uint8 or not (frame.ndim == 2 or (frame.ndim == 3 and frame.shape[2] == 3)):
            raise ValueError(
                f"{entity}: expected a (H, W, 3) BGR or (H, W) grey uint8 image, "
                f"got shape {frame.shape} dtype {frame.dtype}"
            )
        self._log(entity, rr.Image(frame, color_model="L" if frame.ndim == 2 else "BGR"), static=False)

    @_strict
    def encoded_image(self, entity: str, data: bytes, media_type: str = "image/jpeg") -> None:
        """Log a frame that is already JPEG or PNG encoded (as MCAP recordings carry them).

        Passing the bytes through keeps .rrd files as small as the recording, with no decode.
        """
        self._log(entity, rr.EncodedImage(contents=data, media_type=media_type), static=False)

    @_strict
    def pinhole(self, entity: str, K: ArrayLike, width: int, height: int) -> None:
        """Log a camera's intrinsics once, in the OpenCV convention.

        Images logged under ``entity`` are shown through this camera, and, if
        the entity sits under ``world`` with a ``pose``, its frustum is drawn
        in the 3D view.

        Args:
            entity: e.g. ``"camera"``.
            K: 3x3 intrinsic matrix in pixels.
            width: image width in pixels.
            height: image height in pixels.
        """
        self._log(
            entity,
            rr.Pinhole(
                image_from_camera=np.asarray(K, dtype=np.float64),
                width=width,
                height=height,
                camera_xyz=rr.ViewCoordinates.RDF,
            ),
            static=True,
        )

    @_strict
    def text(self, entity: str, text: str, level: str = "INFO") -> None:
        """Log a text event at the current step and time.

        Args:
            entity: e.g. ``"log"``.
            text: the message.
            level: ``"TRACE"``, ``"DEBUG"``, ``"INFO"``, ``"WARN"``,
                ``"ERROR"`` or ``"CRITICAL"``; the viewer filters on it.
        """
        self._log(entity, rr.TextLog(text, level=level), static=False)


def spatial_and_series_blueprint(
    spatial_origin: str = "world",
    series_origin: str = "metrics",
    image_origin: str | None = None,
    text_origin: str | None = None,
) -> Blueprint:
    """Build the standard layout: a 3D view beside a column of 2D panels.

    The right column holds the camera image (if any) above the time series
    (and the text log, if any). The time panel opens on the ``step``
    timeline, the one shared with the tables.

    Args:
        spatial_origin: root entity of the 3D view.
        series_origin: root entity of the time-series view.
        image_origin: pinhole entity whose images are shown, or None.
        text_origin: root entity of the text-log view, or None.

    Returns:
        A blueprint to pass to ``Recording``.
    """
    column: list[rrb.View] = []
    if image_origin is not None:
        column.append(rrb.Spatial2DView(origin=image_origin, name=image_origin))
    column.append(rrb.TimeSeriesView(origin=series_origin, name=series_origin))
    if text_origin is not None:
        column.append(rrb.TextLogView(origin=text_origin, name=text_origin))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin=spatial_origin, name=spatial_origin),
            rrb.Vertical(*column),
            column_shares=[2, 1],
        ),
        rrb.TimePanel(timeline=STEP_TIMELINE),
    )


def rerun_executable() -> Path:
    """Return the ``rerun`` CLI installed with this interpreter's rerun-sdk.

    Using the one beside ``sys.executable`` (not whatever is on PATH) makes
    sure the CLI is the same pinned version as the SDK that wrote the file.

    Raises:
        FileNotFoundError: if the environment has no ``rerun`` executable.
    """
    exe = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if not exe.is_file():
        raise FileNotFoundError(f"no rerun executable beside {sys.executable}; is rerun-sdk installed?")
    return exe


def verify_rrd(path: str | os.PathLike[str]) -> None:
    """Check that an .rrd file is complete and loadable by this Rerun version.

    Runs ``rerun rrd verify``, which decodes every message and requires the
    RRD footer (written only when a recording is closed properly).

    Args:
        path: the .rrd file.

    Raises:
        RuntimeError: with the CLI's output, if verification fails.
    """
    result = subprocess.run(
        [str(rerun_executable()), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        output = "\n".join(part.strip() for part in (result.stdout, result.stderr) if part.strip())
        raise RuntimeError(f"rerun rrd verify failed for {path}:\n{output}")


@dataclass(frozen=True)
class RrdSummary:
    """What a recording holds, read from the .rrd without a viewer.

    Attributes:
        application_id: the recording's application id.
        recording_id: the recording's id.
        entity_paths: entities with data, in Rerun's form (``"/world/object"``).
        timelines: timeline names, e.g. ``{"step", "time"}``.
        temporal_rows: per entity, the number of rows logged on a timeline
            (static data is not counted), e.g. ``{"/world/object": 10}``.
        has_blueprint: whether a default blueprint is stored in the file.
    """

    application_id: str
    recording_id: str
    entity_paths: frozenset[str]
    timelines: frozenset[str]
    temporal_rows: dict[str, int]
    has_blueprint: bool


def summarize_rrd(path: str | os.PathLike[str]) -> RrdSummary:
    """Read the first recording's entities, timelines and row counts.

    Used by tests and ``dexter view`` to check that a flow logged what it
    should, without starting a viewer. Chunks are decoded to count rows, so
    this reads the whole file.

    Args:
        path: the .rrd file.

    Returns:
        The summary of the first recording in the file.

    Raises:
        ValueError: if the file is missing or holds no recording.
    """
    reader = rerun.chunk.RrdReader(str(path))
    recordings = reader.recordings()
    if not recordings:
        raise ValueError(f"{path}: no recording in the file")
    entry = recordings[0]
    store = reader.store(store=entry)
    schema = store.schema()
    temporal_rows: dict[str, int] = {}
    for chunk in store.stream().to_chunks():
        if not chunk.is_static:
            temporal_rows[chunk.entity_path] = temporal_rows.get(chunk.entity_path, 0) + chunk.num_rows
    return RrdSummary(
        application_id=entry.application_id,
        recording_id=entry.recording_id,
        entity_paths=frozenset(schema.entity_paths()),
        timelines=frozenset(column.name for column in schema.index_columns()),
        temporal_rows=temporal_rows,
        has_blueprint=bool(reader.blueprints()),
    )
