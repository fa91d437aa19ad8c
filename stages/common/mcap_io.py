"""Writing and reading MCAP push recordings through the channel contract of ``schemas/channels.py``.

Every topic's schema name and encoding come from the contract, so a recording written here opens in
Foxglove and in ``rerun`` with typed channels, and a recording read here is checked before any stage
relies on it. Foxglove messages are protobuf (schema data: a serialized ``FileDescriptorSet`` with all
dependencies); our own messages are compact JSON with their JSON Schema as the channel's schema.

Writing is deterministic: the same calls give a byte-identical file (the MCAP writer embeds no wall
clock; the header's library string is constant for an installed environment).
"""

import json
import os
import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import cv2
import numpy as np
import zstandard
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.message import DecodeError
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import McapReader, make_reader
from mcap.records import Schema
from mcap.well_known import MessageEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_protobuf.schema import build_file_descriptor_set

from schemas.channels import JSON, PROTOBUF, channel_spec, message_schema
from schemas.errors import InputError
from schemas.message_check import conformance_test, first_problem
from stages.common.atomic import AtomicFile

LIBRARY = f"dexter {LIBRARY_IDENTIFIER}"
"""Header library string of our recordings."""

_PROTOBUF_CLASSES = {
    cls.DESCRIPTOR.full_name: cls for cls in (PoseInFrame, FrameTransform, CompressedImage, CameraCalibration)
}
_POSE = PoseInFrame.DESCRIPTOR.full_name
_IMAGE_FORMATS = ("png", "jpeg", "webp")
_UINT32 = 2**32
_UINT64 = 2**64
# What a damaged or foreign file makes the mcap reader raise: its own errors, and the low-level ones it
# lets through when it parses garbage (short reads, bad opcodes, bad lengths, bad zstd frames, huge
# lengths, and protobuf's TypeError for a schema that does not build into a descriptor pool).
_READ_ERRORS = (
    McapError,
    OSError,
    EOFError,
    ValueError,
    KeyError,
    IndexError,
    OverflowError,
    TypeError,
    struct.error,
    zstandard.ZstdError,
)


def _vector(values: Sequence[float], length: int, what: str, source: Path, topic: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.shape != (length,) or not np.isfinite(array).all():
        raise InputError(f"{what} must be {length} finite numbers, got {values!r}", source=source, field=topic)
    return array


def _to_json(value: Any) -> Any:
    """Lets numpy scalars and arrays go into JSON messages as plain numbers and lists."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


class RecordingWriter:
    """Writes one push recording, atomically: the file appears at ``path`` only when the block ends well.

    Use as a context manager. Channels and schemas are registered on first use of a topic, with the
    schema name from the contract; a topic outside the contract, or a method that does not match the
    topic's schema, raises :class:`InputError`. Each message's ``sequence`` carries the step index and
    its publish time equals its log time. Chunks are zstd-compressed.

    Args:
        path: the recording to write. An existing file is replaced only on success; if the block
            raises, the temporary file is removed and ``path`` is left as it was.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._out: AtomicFile | None = None
        self._mcap: Writer | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._json_keys: dict[str, tuple[frozenset[str], frozenset[str] | None]] = {}

    def __enter__(self) -> "RecordingWriter":
        self._schema_ids, self._channel_ids = {}, {}
        self._out = AtomicFile(self.path)
        try:
            self._mcap = Writer(self._out.file, compression=CompressionType.ZSTD)
            self._mcap.start(profile="", library=LIBRARY)
        except BaseException:
            self._out.discard()
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self._mcap.finish()
                self._out.commit()
        finally:
            self._out.discard()
            self._mcap = None

    def _channel(self, topic: str, schema_name: str) -> int:
        """The channel id of ``topic``, registering its schema and channel on first use."""
        if self._mcap is None:
            raise RuntimeError("RecordingWriter is used outside its `with` block")
        spec = channel_spec(topic, self.path)
        if spec.schema_name != schema_name:
            raise InputError(
                f"topic carries {spec.schema_name}, cannot write a {schema_name}", source=self.path, field=topic
            )
        if topic not in self._channel_ids:
            if spec.schema_name not in self._schema_ids:
                if spec.message_encoding == PROTOBUF:
                    cls = _PROTOBUF_CLASSES[spec.schema_name]
                    data = build_file_descriptor_set(cls).SerializeToString(deterministic=True)
                else:
                    data = json.dumps(message_schema(spec.schema_name), sort_keys=True, separators=(",", ":")).encode()
                self._schema_ids[spec.schema_name] = self._mcap.register_schema(
                    name=spec.schema_name, encoding=spec.schema_encoding, data=data
                )
            self._channel_ids[topic] = self._mcap.register_channel(
                topic=topic,
                message_encoding=spec.message_encoding,
                schema_id=self._schema_ids[spec.schema_name],
                metadata={},
            )
        return self._channel_ids[topic]

    def declare(self, topic: str) -> None:
        """Registers ``topic``'s channel now, so that the recording has it even if no message follows."""
        self._channel(topic, channel_spec(topic, self.path).schema_name)

    def _write(self, topic: str, log_time_ns: int, sequence: int, data: bytes, schema_name: str) -> None:
        if not 0 <= int(log_time_ns) < _UINT64:
            raise InputError(f"log time {log_time_ns} ns is not a uint64", source=self.path, field=topic)
        if not 0 <= int(sequence) < _UINT32:
            raise InputError(f"sequence {sequence} is not a uint32", source=self.path, field=topic)
        channel_id = self._channel(topic, schema_name)
        self._mcap.add_message(
            channel_id=channel_id,
            log_time=int(log_time_ns),
            data=data,
            publish_time=int(log_time_ns),
            sequence=int(sequence),
        )

    def pose(
        self,
        topic: str,
        log_time_ns: int,
        sequence: int,
        position: Sequence[float],
        quat_xyzw: Sequence[float],
        frame_id: str = "world",
    ) -> None:
        """Writes a ``foxglove.PoseInFrame`` (position in metres, quaternion xyzw) stamped ``log_time_ns``."""
        x, y, z = _vector(position, 3, "position", self.path, topic)
        qx, qy, qz, qw = _vector(quat_xyzw, 4, "quaternion", self.path, topic)
        message = PoseInFrame(
            frame_id=frame_id,
            pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        )
        message.timestamp.FromNanoseconds(int(log_time_ns))
        self._write(topic, log_time_ns, sequence, message.SerializeToString(), _POSE)

    def transform(
        self,
        topic: str,
        log_time_ns: int,
        sequence: int,
        parent: str,
        child: str,
        position: Sequence[float],
        quat: Sequence[float],
    ) -> None:
        """Writes a ``foxglove.FrameTransform``: the pose of frame ``child`` in frame ``parent`` (quat xyzw)."""
        x, y, z = _vector(position, 3, "translation", self.path, topic)
        qx, qy, qz, qw = _vector(quat, 4, "quaternion", self.path, topic)
        message = FrameTransform(
            parent_frame_id=parent,
            child_frame_id=child,
            translation=Vector3(x=x, y=y, z=z),
            rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
        )
        message.timestamp.FromNanoseconds(int(log_time_ns))
        self._write(topic, log_time_ns, sequence, message.SerializeToString(), FrameTransform.DESCRIPTOR.full_name)

    def image(
        self,
        topic: str,
        log_time_ns: int,
        sequence: int,
        image_bgr_uint8: np.ndarray,
        frame_id: str = "camera",
        fmt: str = "png",
        quality: int = 90,
    ) -> None:
        """Writes a ``foxglove.CompressedImage``, encoded by OpenCV.

        Args:
            topic: an image topic of the contract.
            log_time_ns: log time and message timestamp, nanoseconds.
            sequence: step index.
            image_bgr_uint8: the image, (H, W, 3) uint8 in OpenCV's BGR channel order.
            frame_id: the camera's frame.
            fmt: "png" (lossless, the default), "jpeg" or "webp"; each is deterministic for a
                given OpenCV build.
            quality: JPEG or WebP quality, 1–100 (ignored for PNG).
        """
        image = np.asarray(image_bgr_uint8)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise InputError(
                f"image must be (H, W, 3) uint8, got {image.shape} {image.dtype}", source=self.path, field=topic
            )
        if fmt not in _IMAGE_FORMATS:
            raise InputError(
                f"image format '{fmt}' is not one of {', '.join(_IMAGE_FORMATS)}", source=self.path, field=topic
            )
        options = {"jpeg": [cv2.IMWRITE_JPEG_QUALITY, quality], "webp": [cv2.IMWRITE_WEBP_QUALITY, quality]}
        ok, encoded = cv2.imencode(f".{fmt}", image, options.get(fmt, []))
        if not ok:
            raise InputError(f"OpenCV could not encode the image as {fmt}", source=self.path, field=topic)
        message = CompressedImage(frame_id=frame_id, data=encoded.tobytes(), format=fmt)
        message.timestamp.FromNanoseconds(int(log_time_ns))
        self._write(topic, log_time_ns, sequence, message.SerializeToString(), CompressedImage.DESCRIPTOR.full_name)

    def calibration(
        self,
        topic: str,
        log_time_ns: int,
        frame_id: str,
        width: int,
        height: int,
        K: np.ndarray,
        D: Sequence[float] | None = None,
        P: np.ndarray | None = None,
    ) -> None:
        """Writes a ``foxglove.CameraCalibration`` of a pinhole camera (sequence 0).

        Args:
            topic: a calibration topic of the contract.
            log_time_ns: log time and message timestamp, nanoseconds.
            frame_id: the camera's frame, as in its images.
            width: image width, pixels.
            height: image height, pixels.
            K: 3x3 intrinsic matrix, pixels.
            D: distortion coefficients, 5 (``plumb_bob``) or 8 (``rational_polynomial``); None for none.
            P: 3x4 projection matrix; None for ``[K | 0]``, i.e. a monocular camera.
        """
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise InputError(f"K must be 3x3, got shape {K.shape}", source=self.path, field=topic)
        P = np.hstack([K, np.zeros((3, 1))]) if P is None else np.asarray(P, dtype=np.float64)
        if P.shape != (3, 4):
            raise InputError(f"P must be 3x4, got shape {P.shape}", source=self.path, field=topic)
        D = np.zeros(5) if D is None else np.asarray(D, dtype=np.float64).ravel()
        models = {5: "plumb_bob", 8: "rational_polynomial"}
        if D.size not in models:
            raise InputError(f"D must have 5 or 8 coefficients, got {D.size}", source=self.path, field=topic)
        message = CameraCalibration(
            frame_id=frame_id,
            width=int(width),
            height=int(height),
            distortion_model=models[D.size],
            D=D.tolist(),
            K=K.ravel().tolist(),
            R=np.eye(3).ravel().tolist(),
            P=P.ravel().tolist(),
        )
        message.timestamp.FromNanoseconds(int(log_time_ns))
        self._write(topic, log_time_ns, 0, message.SerializeToString(), CameraCalibration.DESCRIPTOR.full_name)

    def json(self, topic: str, log_time_ns: int, sequence: int, obj: Mapping[str, Any]) -> None:
        """Writes one of our JSON messages (e.g. ``dexter.PushPlan``) on a JSON topic of the contract.

        The object's keys are checked against the schema's ``required`` and ``properties``; values are
        not type-checked. Output is compact with sorted keys, so it is byte-for-byte reproducible.
        Numpy scalars and arrays are written as numbers and lists.

        Raises:
            InputError: the topic is not a JSON topic, a required key is missing, a key is not in the
                schema, or a value is not JSON (NaN and infinity included).
        """
        spec = channel_spec(topic, self.path)
        if spec.message_encoding != JSON:
            raise InputError(
                f"topic carries {spec.schema_name} ({spec.message_encoding}), not JSON", source=self.path, field=topic
            )
        if spec.schema_name not in self._json_keys:
            schema = message_schema(spec.schema_name)
            allowed = None if schema.get("additionalProperties", True) else frozenset(schema.get("properties", {}))
            self._json_keys[spec.schema_name] = (frozenset(schema.get("required", ())), allowed)
        required, allowed = self._json_keys[spec.schema_name]
        missing = sorted(required - set(obj))
        if missing:
            raise InputError(f"{spec.schema_name} message lacks key '{missing[0]}'", source=self.path, field=topic)
        unknown = sorted(set(obj) - allowed) if allowed is not None else []
        if unknown:
            raise InputError(
                f"{spec.schema_name} message has unknown key '{unknown[0]}'", source=self.path, field=topic
            )
        try:
            text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_to_json)
        except (TypeError, ValueError) as error:
            raise InputError(
                f"{spec.schema_name} message is not JSON: {error}", source=self.path, field=topic
            ) from None
        self._write(topic, log_time_ns, sequence, text.encode(), spec.schema_name)

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Writes an MCAP metadata record ``name`` (e.g. the trial's parameters), string keys and values."""
        if self._mcap is None:
            raise RuntimeError("RecordingWriter is used outside its `with` block")
        bad = [key for key, value in data.items() if not isinstance(key, str) or not isinstance(value, str)]
        if bad:
            raise InputError(f"metadata '{name}' must map strings to strings", source=self.path, field=str(bad[0]))
        self._mcap.add_metadata(name, dict(data))


    def attachment(self, name: str, media_type: str, data: bytes) -> None:
        """Attaches a file to the recording (e.g. an object's mesh, ``model/obj``), so the recording
        carries what it needs to be read on another machine."""
        if self._mcap is None:
            raise RuntimeError("RecordingWriter is used outside its `with` block")
        self._mcap.add_attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=bytes(data))


class _JsonDecoderFactory(DecoderFactory):
    """Decodes JSON messages to dicts (the mcap package ships no JSON decoder)."""

    def decoder_for(self, message_encoding: str, schema: Schema | None):
        return json.loads if message_encoding == MessageEncoding.JSON else None


class RecordingReader:
    """Reads a push recording without loading it whole: the summary, then only the chunks asked for.

    The file is opened on first use and checked to be a complete MCAP with a summary; use as a context
    manager, or call :meth:`close`. Protobuf messages decode to protobuf objects (of classes built from
    the file's own schema, so compare fields, not ``isinstance``); JSON messages decode to dicts.

    Args:
        path: the recording.
    """

    def __init__(self, path: str | os.PathLike):
        self._file: BinaryIO | None = None
        self._reader: McapReader | None = None
        self.path = Path(path)
        self._schemas: dict[str, str] = {}
        self._encodings: dict[str, str] = {}
        self._counts: dict[str, int] = {}

    def __enter__(self) -> "RecordingReader":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def close(self) -> None:
        """Closes the file; the reader reopens it if used again."""
        if self._file is not None:
            self._file.close()
        self._file = None
        self._reader = None

    def __del__(self) -> None:
        # A reader used without `with` (common in one-shot stage code) still closes its file.
        self.close()

    def _open(self) -> McapReader:
        if self._reader is not None:
            return self._reader
        if not self.path.is_file():
            raise InputError("no such file", source=self.path)
        file = open(self.path, "rb")
        try:
            reader = make_reader(
                file, validate_crcs=True, decoder_factories=[ProtobufDecoderFactory(), _JsonDecoderFactory()]
            )
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise McapError("no summary section or no statistics")
            channels = summary.channels.values()
            topics = {channel.id: channel.topic for channel in channels}
            self._schemas = {c.topic: summary.schemas[c.schema_id].name if c.schema_id else "" for c in channels}
            self._encodings = {channel.topic: channel.message_encoding for channel in channels}
            self._counts = {topic: 0 for topic in self._schemas}
            for channel_id, count in summary.statistics.channel_message_counts.items():
                self._counts[topics[channel_id]] += count
        except _READ_ERRORS as error:
            file.close()
            raise InputError(f"not an MCAP file, or truncated: {error}", source=self.path) from None
        self._file, self._reader = file, reader
        return reader

    def channels(self) -> dict[str, str]:
        """Topic -> schema name ("" for a channel without schema), for every channel in the file."""
        self._open()
        return dict(self._schemas)

    def message_counts(self) -> dict[str, int]:
        """Topic -> number of messages, from the summary statistics (0 for a channel without messages)."""
        self._open()
        return dict(self._counts)

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata record name -> its key-value pairs."""
        reader = self._open()
        try:
            return {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        except _READ_ERRORS as error:
            raise InputError(f"unreadable metadata: {error}", source=self.path) from None

    def attachments(self) -> dict[str, tuple[str, bytes]]:
        """Attachment name -> (media type, bytes), for every file attached to the recording."""
        reader = self._open()
        try:
            return {record.name: (record.media_type, bytes(record.data)) for record in reader.iter_attachments()}
        except _READ_ERRORS as error:
            raise InputError(f"unreadable attachments: {error}", source=self.path) from None

    def require(self, topics: Iterable[str]) -> None:
        """Checks that the file has each topic, with the contract's schema name and encoding.

        Topics are checked in the order given (sorted, if given as a set), so the error is reproducible.

        Raises:
            InputError: naming the file and the first topic that is missing or has another schema or
                encoding than the contract, or a topic that is not in the contract.
        """
        self._open()
        ordered = sorted(topics) if isinstance(topics, (set, frozenset)) else list(topics)
        for topic in ordered:
            spec = channel_spec(topic, self.path)
            if topic not in self._schemas:
                present = ", ".join(sorted(self._schemas)) or "none"
                raise InputError(
                    f"channel missing from the recording (channels present: {present})", source=self.path, field=topic
                )
            if self._schemas[topic] != spec.schema_name:
                raise InputError(
                    f"channel '{topic}' has schema '{self._schemas[topic]}', expected '{spec.schema_name}'",
                    source=self.path,
                    field=topic,
                )
            if self._encodings[topic] != spec.message_encoding:
                encoding = self._encodings[topic]
                raise InputError(
                    f"channel '{topic}' has message encoding '{encoding}', expected '{spec.message_encoding}'",
                    source=self.path,
                    field=topic,
                )

    def messages(
        self, topic: str, start_ns: int | None = None, end_ns: int | None = None
    ) -> Iterator[tuple[int, int, Any]]:
        """The messages of ``topic`` in log-time order, as ``(log_time_ns, sequence, decoded message)``.

        The topic is checked at once; messages are read chunk by chunk as the iterator is consumed.

        Args:
            topic: a topic of the contract that the file has (checked with :meth:`require`).
            start_ns: first log time included; None for the start of the file.
            end_ns: first log time excluded (the range is half-open); None for the end of the file.

        Raises:
            InputError: at the call, the topic is missing or of the wrong schema; while iterating, a
                message does not decode, or a JSON message does not conform to its schema
                (`schemas.message_check`).
        """
        self.require([topic])
        return self._iterate(topic, start_ns, end_ns)

    def _iterate(self, topic: str, start_ns: int | None, end_ns: int | None) -> Iterator[tuple[int, int, Any]]:
        spec = channel_spec(topic, self.path)
        schema = message_schema(spec.schema_name) if spec.message_encoding == JSON else None
        conforms = conformance_test(schema) if schema is not None else None
        try:
            for _, _, message, decoded in self._open().iter_decoded_messages(
                topics=[topic], starting_at=start_ns, ending_before=end_ns, log_time_order=True
            ):
                problem = None if conforms is None or conforms(decoded) else first_problem(schema, decoded)
                if problem:
                    raise InputError(f"{spec.schema_name} message at log time {message.log_time} ns: {problem}",
                                     source=self.path, field=topic)
                yield message.log_time, message.sequence, decoded
        except (DecodeError, *_READ_ERRORS) as error:
            if isinstance(error, InputError):
                raise
            raise InputError(f"unreadable message: {error}", source=self.path, field=topic) from None

    def poses(
        self, topic: str, start_ns: int | None = None, end_ns: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The ``foxglove.PoseInFrame`` messages of ``topic`` as arrays, for vectorised processing.

        Args:
            topic: a pose topic of the contract that the file has.
            start_ns: first log time included; None for the start of the file.
            end_ns: first log time excluded; None for the end of the file.

        Returns:
            ``(log_time_ns, sequence, positions, quats_xyzw)``: int64 (N,), int64 (N,), float64 (N, 3)
            in metres, float64 (N, 4) scalar last.

        Raises:
            InputError: as for :meth:`messages`, or the topic does not carry poses.
        """
        spec = channel_spec(topic, self.path)
        if spec.schema_name != _POSE:
            raise InputError(f"topic carries {spec.schema_name}, not {_POSE}", source=self.path, field=topic)
        times, sequences, positions, quats = [], [], [], []
        for log_time, sequence, message in self.messages(topic, start_ns, end_ns):
            p, q = message.pose.position, message.pose.orientation
            times.append(log_time)
            sequences.append(sequence)
            positions.append((p.x, p.y, p.z))
            quats.append((q.x, q.y, q.z, q.w))
        return (
            np.asarray(times, dtype=np.int64),
            np.asarray(sequences, dtype=np.int64),
            np.asarray(positions, dtype=np.float64).reshape(-1, 3),
            np.asarray(quats, dtype=np.float64).reshape(-1, 4),
        )
