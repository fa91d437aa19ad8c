"""MCAP recordings: round trips through the channel contract, contract checks, atomicity, determinism.

Also checks that independent readers (the plain mcap reader, ``rerun mcap check``) accept what we write.
"""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from mcap.reader import make_reader
from mcap.writer import Writer

from schemas.channels import CHANNELS, JSON, PUSH_OPTIONAL_TOPICS, PUSH_REQUIRED_TOPICS, channel_spec, message_schema
from schemas.errors import InputError
from schemas.message_check import conformance_test, first_problem
from stages.common.mcap_io import RecordingReader, RecordingWriter

T0 = 1_700_000_000_000_000_000
DT = 10_000_000
N = 6
RNG = np.random.default_rng(7)
FINGER = RNG.normal(size=(N, 3))
OBJECT = RNG.normal(size=(N, 3))
QUATS = RNG.normal(size=(N, 4))
QUATS /= np.linalg.norm(QUATS, axis=1, keepdims=True)
IMAGE = RNG.integers(0, 256, size=(12, 16, 3), dtype=np.uint8)
K = np.array([[500.0, 0.0, 8.0], [0.0, 510.0, 6.0], [0.0, 0.0, 1.0]])
PLAN = {
    "trial": 3,
    "family": "centre",
    "start": [0.1, -0.2, 0.02],
    "end": [0.3, -0.2, 0.02],
    "speed": 0.05,
    "duration": 4.0,
}


def write_recording(path: Path) -> Path:
    """A push recording with every push channel of the contract and two metadata records."""
    with RecordingWriter(path) as rec:
        rec.metadata("batch", {"batch": "1", "object": "box"})
        rec.json("/push/plan", T0, 0, PLAN)
        rec.calibration("/camera/calibration", T0, "camera", 16, 12, K)
        for step in range(N):
            t = T0 + step * DT
            rec.pose("/finger/pose", t, step, FINGER[step], [0.0, 0.0, 0.0, 1.0])
            rec.pose("/object/pose", t, step, OBJECT[step] + 0.001, QUATS[step])
            rec.pose("/object/pose_true", t, step, OBJECT[step], QUATS[step])
            rec.json(
                "/push/contact",
                t,
                step,
                {"trial": 3, "step": step, "in_contact": step > 2, "finger_object_distance": 0.01 * step},
            )
            rec.transform("/tf", t, step, "world", "camera", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0])
        rec.image("/camera/image", T0, 0, IMAGE)
        rec.metadata("trial/000003", {"trial": "3", "start_ns": str(T0)})
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    return write_recording(tmp_path_factory.mktemp("rec") / "push.mcap")


PUSH_TOPICS = PUSH_REQUIRED_TOPICS | PUSH_OPTIONAL_TOPICS


def test_contract_channels_and_required_topics():
    assert PUSH_OPTIONAL_TOPICS == {"/camera/image", "/camera/calibration", "/tf"}
    assert PUSH_REQUIRED_TOPICS == {"/finger/pose", "/object/pose", "/object/pose_true", "/push/plan", "/push/contact"}
    assert channel_spec("/push/plan").schema_encoding == "jsonschema"
    assert channel_spec("/tf") == ("foxglove.FrameTransform", "protobuf")
    with pytest.raises(InputError, match="/nope"):
        channel_spec("/nope")


@pytest.mark.parametrize("name", sorted({s.schema_name for s in CHANNELS.values() if s.message_encoding == JSON}))
def test_json_message_schemas_load_from_the_package_and_are_draft_2020_12(name):
    schema = message_schema(name)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["title"] == name
    assert set(schema["required"]) == set(schema["properties"])
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator.check_schema(schema)


def test_example_messages_validate_against_their_schemas():
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(PLAN, message_schema("dexter.PushPlan"))
    contact = {"trial": 3, "step": 0, "in_contact": False, "finger_object_distance": 0.0}
    jsonschema.validate(contact, message_schema("dexter.Contact"))


def test_unknown_message_schema_raises_input_error():
    with pytest.raises(InputError, match="dexter.Nope"):
        message_schema("dexter.Nope")


def test_channels_counts_and_metadata(recording):
    with RecordingReader(recording) as reader:
        assert reader.channels() == {topic: CHANNELS[topic].schema_name for topic in PUSH_TOPICS}
        counts = reader.message_counts()
        assert counts["/finger/pose"] == N and counts["/push/contact"] == N and counts["/push/plan"] == 1
        assert counts["/camera/image"] == 1 and counts["/camera/calibration"] == 1 and counts["/tf"] == N
        assert reader.metadata() == {
            "batch": {"batch": "1", "object": "box"},
            "trial/000003": {"trial": "3", "start_ns": str(T0)},
        }
        reader.require(PUSH_REQUIRED_TOPICS)
        reader.require(PUSH_TOPICS)


def test_pose_round_trip_is_exact(recording):
    with RecordingReader(recording) as reader:
        times, sequence, positions, quats = reader.poses("/object/pose_true")
        assert times.dtype == np.int64 and sequence.dtype == np.int64
        np.testing.assert_array_equal(times, T0 + np.arange(N) * DT)
        np.testing.assert_array_equal(sequence, np.arange(N))
        np.testing.assert_array_equal(positions, OBJECT)
        np.testing.assert_array_equal(quats, QUATS)
        _, _, finger, finger_quats = reader.poses("/finger/pose")
        np.testing.assert_array_equal(finger, FINGER)
        np.testing.assert_array_equal(finger_quats, np.tile([0.0, 0.0, 0.0, 1.0], (N, 1)))
        _, _, message = next(reader.messages("/finger/pose"))
        assert message.frame_id == "world"
        assert message.timestamp.ToNanoseconds() == T0


def test_time_window_is_half_open(recording):
    with RecordingReader(recording) as reader:
        times, sequence, positions, _ = reader.poses("/finger/pose", T0 + DT, T0 + 3 * DT)
        np.testing.assert_array_equal(sequence, [1, 2])
        assert positions.shape == (2, 3)
        times, _, positions, quats = reader.poses("/finger/pose", T0 + N * DT)
        assert times.shape == (0,) and positions.shape == (0, 3) and quats.shape == (0, 4)


def test_json_round_trip(recording):
    with RecordingReader(recording) as reader:
        assert list(reader.messages("/push/plan")) == [(T0, 0, PLAN)]
        contacts = [message for _, _, message in reader.messages("/push/contact")]
        assert [c["in_contact"] for c in contacts] == [False, False, False, True, True, True]
        assert contacts[2] == {"trial": 3, "step": 2, "in_contact": False, "finger_object_distance": 0.02}


def test_image_calibration_and_transform_round_trip(recording):
    with RecordingReader(recording) as reader:
        [(_, _, image)] = reader.messages("/camera/image")
        assert image.format == "png" and image.frame_id == "camera"
        decoded = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR)
        np.testing.assert_array_equal(decoded, IMAGE)
        [(_, sequence, calibration)] = reader.messages("/camera/calibration")
        assert sequence == 0
        assert (calibration.width, calibration.height, calibration.frame_id) == (16, 12, "camera")
        np.testing.assert_array_equal(np.reshape(calibration.K, (3, 3)), K)
        np.testing.assert_array_equal(np.reshape(calibration.P, (3, 4)), np.hstack([K, np.zeros((3, 1))]))
        assert calibration.distortion_model == "plumb_bob" and list(calibration.D) == [0.0] * 5
        _, _, transform = next(reader.messages("/tf"))
        assert (transform.parent_frame_id, transform.child_frame_id) == ("world", "camera")
        assert (transform.translation.z, transform.rotation.w) == (1.0, 1.0)


def test_writing_is_deterministic(tmp_path, recording):
    assert write_recording(tmp_path / "again.mcap").read_bytes() == recording.read_bytes()


def test_plain_mcap_reader_sees_every_channel_with_a_schema(recording):
    with open(recording, "rb") as f:
        reader = make_reader(f)
        seen = {}
        for schema, channel, _ in reader.iter_messages():
            seen[channel.topic] = (schema.name, schema.encoding, channel.message_encoding, schema.data)
    assert set(seen) == PUSH_TOPICS
    for topic, (name, schema_encoding, message_encoding, data) in seen.items():
        spec = CHANNELS[topic]
        assert (name, schema_encoding, message_encoding) == (
            spec.schema_name,
            spec.schema_encoding,
            spec.message_encoding,
        )
        assert data
        if message_encoding == "protobuf":
            files = {fd.name for fd in FileDescriptorSet.FromString(data).file}
            assert "google/protobuf/timestamp.proto" in files
        else:
            assert json.loads(data) == message_schema(name)


def test_rerun_mcap_check_accepts_the_recording(recording):
    rerun = Path(sys.executable).parent / "rerun"
    assert rerun.exists(), f"rerun CLI not found at {rerun}; is rerun-sdk installed?"
    subprocess.run([rerun, "analytics", "disable"], capture_output=True, timeout=60)
    result = subprocess.run([rerun, "mcap", "check", recording], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    for topic in PUSH_TOPICS:
        assert topic in result.stdout


def test_failed_recording_leaves_no_file_and_keeps_the_old_one(tmp_path):
    path = tmp_path / "push.mcap"
    with pytest.raises(RuntimeError, match="sim crashed"):
        with RecordingWriter(path) as rec:
            rec.pose("/finger/pose", T0, 0, [0, 0, 0], [0, 0, 0, 1])
            raise RuntimeError("sim crashed")
    assert list(tmp_path.iterdir()) == []
    write_recording(path)
    before = path.read_bytes()
    with pytest.raises(InputError):
        with RecordingWriter(path) as rec:
            rec.pose("/finger/pose", T0, 0, [0, 0], [0, 0, 0, 1])
    assert [p.name for p in tmp_path.iterdir()] == ["push.mcap"]
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    "write, match",
    [
        (lambda rec: rec.pose("/no/such/topic", T0, 0, [0, 0, 0], [0, 0, 0, 1]), "'/no/such/topic'.*not a topic"),
        (lambda rec: rec.pose("/push/plan", T0, 0, [0, 0, 0], [0, 0, 0, 1]), "'/push/plan'.*carries dexter.PushPlan"),
        (lambda rec: rec.json("/finger/pose", T0, 0, PLAN), "'/finger/pose'.*not JSON"),
        (
            lambda rec: rec.json("/push/plan", T0, 0, {k: v for k, v in PLAN.items() if k != "speed"}),
            "lacks key 'speed'",
        ),
        (lambda rec: rec.json("/push/plan", T0, 0, {**PLAN, "colour": "red"}), "unknown key 'colour'"),
        (lambda rec: rec.json("/push/plan", T0, 0, {**PLAN, "speed": float("nan")}), "not JSON"),
        (lambda rec: rec.pose("/finger/pose", T0, 2**32, [0, 0, 0], [0, 0, 0, 1]), "uint32"),
        (lambda rec: rec.pose("/finger/pose", -1, 0, [0, 0, 0], [0, 0, 0, 1]), "uint64"),
        (lambda rec: rec.image("/camera/image", T0, 0, np.zeros((4, 4), np.uint8)), "uint8"),
        (lambda rec: rec.calibration("/camera/calibration", T0, "camera", 4, 4, np.eye(3), D=[0.0] * 4), "5 or 8"),
        (lambda rec: rec.metadata("batch", {"seed": 3}), "strings"),
    ],
)
def test_writer_refuses_bad_messages_naming_the_channel(tmp_path, write, match):
    path = tmp_path / "bad.mcap"
    with pytest.raises(InputError, match=match) as caught:
        with RecordingWriter(path) as rec:
            write(rec)
    assert "bad.mcap" in str(caught.value)
    assert not path.exists()


def test_json_accepts_numpy_values(tmp_path):
    plan = {**PLAN, "trial": np.int64(3), "start": np.array(PLAN["start"]), "speed": np.float32(0.5)}
    with RecordingWriter(tmp_path / "np.mcap") as rec:
        rec.json("/push/plan", T0, 0, plan)
    with RecordingReader(tmp_path / "np.mcap") as reader:
        [(_, _, message)] = reader.messages("/push/plan")
    assert message == {**PLAN, "speed": 0.5}


def test_missing_channel_is_named(tmp_path):
    path = tmp_path / "partial.mcap"
    with RecordingWriter(path) as rec:
        rec.pose("/finger/pose", T0, 0, [0, 0, 0], [0, 0, 0, 1])
    with RecordingReader(path) as reader:
        with pytest.raises(InputError, match="missing") as caught:
            reader.require(["/finger/pose", "/object/pose", "/push/plan"])
        assert "partial.mcap" in str(caught.value) and "'/object/pose'" in str(caught.value)
        assert caught.value.field == "/object/pose"
        with pytest.raises(InputError, match="'/push/contact'"):
            reader.messages("/push/contact")


def test_wrong_schema_channel_is_named(tmp_path):
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("foo", "jsonschema", b"{}")
        channel = writer.register_channel("/finger/pose", "json", schema)
        writer.add_message(channel, T0, b"{}", T0)
        writer.finish()
    with RecordingReader(path) as reader, pytest.raises(InputError) as caught:
        reader.require(["/finger/pose"])
    message = str(caught.value)
    assert "foreign.mcap" in message
    assert "channel '/finger/pose' has schema 'foo', expected 'foxglove.PoseInFrame'" in message


def test_not_an_mcap_file_and_truncated_file_are_refused(tmp_path, recording):
    text = tmp_path / "notes.mcap"
    text.write_text("this is not a recording\n")
    with pytest.raises(InputError, match="not an MCAP") as caught:
        RecordingReader(text).channels()
    assert "notes.mcap" in str(caught.value)
    data = recording.read_bytes()
    truncated = tmp_path / "cut.mcap"
    for size in (4, 100, len(data) // 2, len(data) - 1):
        truncated.write_bytes(data[:size])
        with pytest.raises(InputError, match="cut.mcap"):
            RecordingReader(truncated).channels()
    with pytest.raises(InputError, match="no such file"):
        RecordingReader(tmp_path / "absent.mcap").channels()


def raw_recording(path, topic, schema_name, messages):
    """A recording written around our writer's checks, as a foreign or damaged one may be."""
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema(schema_name, "jsonschema", json.dumps(message_schema(schema_name)).encode())
        channel = writer.register_channel(topic, "json", schema)
        for k, message in enumerate(messages):
            writer.add_message(channel, T0 + k, json.dumps(message).encode(), T0 + k)
        writer.finish()
    return path


@pytest.mark.parametrize("change, named", [
    (lambda m: m.pop("trial"), "lacks key 'trial'"),
    (lambda m: m.update(start=[0.1, 0.2]), "'start' has 2 items, at least 3 needed"),
    (lambda m: m.update(trial="seven"), "'trial' is a string, not integer"),
    (lambda m: m.update(speed=0.0), "'speed' is 0.0, beyond its exclusiveMinimum 0"),
    (lambda m: m.update(end=[0.1, None, 0.3]), "'end[1]' is a null, not number"),
    (lambda m: m.update(colour="red"), "unknown key 'colour'"),
])
def test_a_json_message_that_breaks_its_schema_is_refused_on_read_by_name(tmp_path, change, named):
    plan = dict(PLAN)
    change(plan)
    path = raw_recording(tmp_path / "plan.mcap", "/push/plan", "dexter.PushPlan", [PLAN, plan])
    with RecordingReader(path) as reader, pytest.raises(InputError) as caught:
        list(reader.messages("/push/plan"))
    assert named in str(caught.value) and "plan.mcap" in str(caught.value) and caught.value.field == "/push/plan"


def test_the_message_check_agrees_with_a_json_schema_validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = message_schema("dexter.TactileFrame")
    good = {"grasp": "g", "sample": 0, "t": 0.1, "pads": {"thumb": [[0, 4095], [12, 7]]}}
    variants = [good, {**good, "sample": -1}, {**good, "pads": {"thumb": [[0, 4096]]}},
                {**good, "pads": {"thumb": [[0, 1.5]]}}, {**good, "pads": {"thumb": [0, 1]}}, {**good, "t": True},
                {k: v for k, v in good.items() if k != "pads"}, {**good, "sample": 2.0}]
    for message in variants:
        ours = first_problem(schema, message)
        theirs = next(iter(jsonschema.Draft202012Validator(schema).iter_errors(message)), None)
        assert (ours is None) == (theirs is None) == conformance_test(schema)(message), (message, ours, theirs)
