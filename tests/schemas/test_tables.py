"""The table registry: every column has a unit and a description, and the declared tables have their columns."""

import pyarrow as pa
import pytest

from schemas import tables
from schemas.errors import InputError
from schemas.tables import TABLES, field, pose_columns, pose_fields, table, table_schema

UNITS = {"m", "rad", "s", "ms", "deg", "Hz", "mm·steps", "1", ""}


@pytest.mark.parametrize("name", sorted(TABLES))
def test_every_field_has_a_known_unit_and_a_description(name):
    schema = TABLES[name]
    assert schema.metadata[b"table"] == name.encode()
    for f in schema:
        assert f.metadata is not None, f.name
        assert f.metadata[b"unit"].decode() in UNITS, f.name
        assert f.metadata[b"description"].strip(), f.name


def test_the_tables_of_the_push_stages_are_declared():
    assert {"push_steps", "trials", "prediction_errors", "push_results", "push_summary"} <= set(TABLES)


def test_push_steps_columns_types_and_units():
    schema = table_schema("push_steps")
    poses = pose_columns("finger") + pose_columns("object") + pose_columns("true_object")
    assert schema.names == ["trial", "step", "time", *poses, "contact"]
    assert schema.field("trial").type == pa.int32()
    assert schema.field("contact").type == pa.bool_()
    assert schema.field("time").metadata[b"unit"] == b"s"
    assert schema.field("true_object_z").metadata[b"unit"] == b"m"
    assert schema.field("object_qw").metadata[b"unit"] == b"1"


def test_trials_columns_types_and_units():
    schema = table_schema("trials")
    assert schema.field("seed").type == pa.int64()
    assert schema.field("object").type == pa.string()
    assert schema.field("max_tilt").metadata[b"unit"] == b"deg"
    assert schema.field("travel").metadata[b"unit"] == b"m"
    assert schema.names[-2:] == ["toppled", "moved"]


def test_error_tables_units():
    errors = table_schema("prediction_errors")
    assert [errors.field(n).metadata[b"unit"] for n in ("E_av", "E_av_norm", "E_f", "E_f_norm")] == [
        b"m",
        b"1",
        b"m",
        b"1",
    ]
    results = table_schema("push_results")
    assert results.field("n_test").type == pa.int32()
    assert {"experiment", "pool_trials", "train_trials", "predictor", "fold", "E_av", "E_av_norm", "E_f", "E_f_norm",
            "violations", "finger_penetration", "ground_penetration"} <= set(results.names)
    summary = table_schema("push_summary")
    assert summary.field("E_av_std").metadata[b"unit"] == b"m"
    assert summary.field("E_av_norm_std").metadata[b"unit"] == b"1"


def test_pose_fields_are_seven_float_columns_position_then_xyzw():
    fields = pose_fields("hand", "hand pose")
    assert [f.name for f in fields] == ["hand_x", "hand_y", "hand_z", "hand_qx", "hand_qy", "hand_qz", "hand_qw"]
    assert all(f.type == pa.float64() for f in fields)
    assert [f.metadata[b"unit"] for f in fields] == [b"m"] * 3 + [b"1"] * 4
    assert all(b"hand pose" in f.metadata[b"description"] for f in fields)


def test_unknown_table_raises_input_error_naming_it():
    with pytest.raises(InputError, match="no_such_table") as caught:
        table_schema("no_such_table")
    assert caught.value.field == "no_such_table"


def test_table_registers_a_new_table_and_refuses_duplicates(monkeypatch):
    monkeypatch.setattr(tables, "TABLES", dict(TABLES))
    schema = table("scratch", "a test table", [field("k", pa.int32(), "", "a key")])
    assert tables.table_schema("scratch") is schema
    with pytest.raises(ValueError, match="declared twice"):
        table("scratch", "again", [field("k", pa.int32(), "", "a key")])
    with pytest.raises(ValueError, match="duplicate"):
        table("twice", "dup", [field("k", pa.int32(), "", "a"), field("k", pa.int32(), "", "b")])
    with pytest.raises(ValueError, match="no unit"):
        table("unitless", "no unit", [pa.field("k", pa.int32())])


def test_the_grasp_tables_name_the_hands_pads_joints_moments_and_levels():
    from stages.grasp.hand import JOINTS, PADS
    from stages.grasp.moments import MOMENTS
    from stages.grasp.physical_test import LEVELS

    sequences = table_schema("grasp_sequences").names
    assert [f"{pad.name}_{m}" for pad in PADS for m in MOMENTS] == sequences[3:3 + 36]
    assert [f"joint_{joint}" for joint in JOINTS] == sequences[3 + 36:]
    counts = table_schema("grasp_counts").names
    start = counts.index("unstable") + 1
    assert list(LEVELS) == counts[start:start + len(LEVELS)]
