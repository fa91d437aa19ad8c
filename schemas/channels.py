"""The MCAP channel contract of our recordings (pushes and grasps): which topics exist and what each carries.

Writers and readers of recordings both check against :data:`CHANNELS`, so a recording that opens
without error has the schemas every stage expects. Foxglove messages are protobuf; our own messages
(``dexter.*``) are JSON described by the JSON Schemas in ``schemas/messages/<name>.json``.
"""

import json
from importlib import resources
from types import MappingProxyType
from typing import NamedTuple

from schemas.errors import InputError

PROTOBUF = "protobuf"
JSON = "json"

_SCHEMA_ENCODINGS = {PROTOBUF: "protobuf", JSON: "jsonschema"}


class ChannelSpec(NamedTuple):
    """What one topic carries.

    Attributes:
        schema_name: MCAP schema name, e.g. ``"foxglove.PoseInFrame"``.
        message_encoding: MCAP message encoding, ``"protobuf"`` or ``"json"``.
    """

    schema_name: str
    message_encoding: str

    @property
    def schema_encoding(self) -> str:
        """MCAP schema encoding that goes with the message encoding (``"jsonschema"`` for JSON)."""
        return _SCHEMA_ENCODINGS[self.message_encoding]


CHANNELS: MappingProxyType[str, ChannelSpec] = MappingProxyType(
    {
        "/finger/pose": ChannelSpec("foxglove.PoseInFrame", PROTOBUF),
        "/object/pose": ChannelSpec("foxglove.PoseInFrame", PROTOBUF),  # observed, with tracker-like noise
        "/object/pose_true": ChannelSpec("foxglove.PoseInFrame", PROTOBUF),  # ground truth
        "/push/plan": ChannelSpec("dexter.PushPlan", JSON),
        "/push/contact": ChannelSpec("dexter.Contact", JSON),
        "/camera/image": ChannelSpec("foxglove.CompressedImage", PROTOBUF),
        "/camera/calibration": ChannelSpec("foxglove.CameraCalibration", PROTOBUF),
        "/tf": ChannelSpec("foxglove.FrameTransform", PROTOBUF),
        "/grasp/tactile": ChannelSpec("dexter.TactileFrame", JSON),
        "/grasp/joints": ChannelSpec("dexter.JointState", JSON),
        "/grasp/hand_pose": ChannelSpec("foxglove.PoseInFrame", PROTOBUF),  # the wrist (palm frame)
        "/grasp/object_pose": ChannelSpec("foxglove.PoseInFrame", PROTOBUF),
        "/grasp/result": ChannelSpec("dexter.GraspResult", JSON),
        "/touch/electrodes": ChannelSpec("dexter.ElectrodeFrame", JSON),  # real tactile sensors' electrodes
        "/touch/label": ChannelSpec("dexter.TouchLabel", JSON),
    }
)
"""Topic -> what it carries, for every topic a push or grasp recording may have."""

GRASP_TOPICS = frozenset(topic for topic in CHANNELS if topic.startswith("/grasp/"))
"""Topics every grasp recording has (and only those)."""

TOUCH_TOPICS = frozenset(topic for topic in CHANNELS if topic.startswith("/touch/"))
"""Topics every recording of imported real grasps has: a tactile snapshot per grasp and its label,
for sensors that are not our hand's pads (electrodes rather than texel grids; no joints, no poses)."""

PUSH_OPTIONAL_TOPICS = frozenset({"/camera/image", "/camera/calibration", "/tf"})
"""Topics a push recording may lack: the camera and the transform tree."""

PUSH_REQUIRED_TOPICS = frozenset(CHANNELS) - PUSH_OPTIONAL_TOPICS - GRASP_TOPICS - TOUCH_TOPICS
"""Topics every push recording has."""


def channel_spec(topic: str, source: object | None = None) -> ChannelSpec:
    """What ``topic`` carries under the contract.

    Args:
        topic: the topic.
        source: what to name in the error, usually the recording being written or read.

    Raises:
        InputError: the topic is not part of the contract.
    """
    try:
        return CHANNELS[topic]
    except KeyError:
        known = ", ".join(sorted(CHANNELS))
        raise InputError(f"not a topic of our recordings; known: {known}", source=source, field=topic) from None


def message_schema(name: str) -> dict:
    """The JSON Schema of one of our own JSON messages, read from the installed package data.

    Args:
        name: schema name, e.g. ``"dexter.PushPlan"``.

    Returns:
        The parsed JSON Schema (draft 2020-12); a fresh dict on every call, so callers may change it.

    Raises:
        InputError: no JSON message of that name is declared.
    """
    names = sorted(spec.schema_name for spec in CHANNELS.values() if spec.message_encoding == JSON)
    if name not in names:
        raise InputError(f"no JSON message schema of that name; known: {', '.join(names)}", field=name)
    return json.loads(
        resources.files("schemas").joinpath("messages").joinpath(f"{name}.json").read_text(encoding="utf-8")
    )
