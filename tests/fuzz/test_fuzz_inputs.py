"""Fuzzing the edges where users' input enters: config values, mesh files, damaged recordings and
damaged tables. Each case must end in a correct result or an `InputError` naming the key or the
file: never another exception, which the CLI would show as a traceback. Example counts are kept
small so that the suite stays fast; a failure prints the input that caused it."""

import dataclasses
import math
import shutil
from dataclasses import asdict

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline import config as configlib
from pipeline.configs import PushSimConfig
from schemas.errors import InputError
from stages.common.parquet_io import read_table, write_table
from stages.push.extract import extract_push
from stages.push.noise import NoiseParams
from stages.push.objects import load_object
from stages.push.simulate import simulate_batch
from stages.push.world import WorldParams

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def numeric_keys(cls, prefix=""):
    """The dotted keys of a config's numbers, sections included."""
    keys = []
    for f in dataclasses.fields(cls):
        value = getattr(cls(), f.name)
        if dataclasses.is_dataclass(value):
            keys += numeric_keys(type(value), f"{prefix}{f.name}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            keys.append(prefix + f.name)
    return keys


KEYS = [key for key in numeric_keys(PushSimConfig) if not key.startswith("camera.")]  # the camera is off
VALUES = st.one_of(st.integers(-10**15, 10**15), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e308", "true", '"x"', "[1, 2]"]))


@FUZZ
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_a_config_value_resolves_or_is_refused_naming_its_key(key, value):
    text = value if isinstance(value, str) else repr(value)  # TOML reads nan, inf and -inf as Python writes them
    try:
        config = configlib.resolve(PushSimConfig, overrides=[f"{key}={text}"])
    except InputError as error:
        assert error.field == key or (error.field or "").startswith(key), (key, text, str(error))
        return
    resolved = config
    for part in key.split("."):
        resolved = getattr(resolved, part)
    assert isinstance(resolved, (int, float)) and math.isfinite(resolved)


COORDINATES = st.one_of(st.floats(-0.2, 0.2), st.sampled_from([float("nan"), float("inf"), 1e30, 0.0]))


@st.composite
def obj_texts(draw):
    vertices = draw(st.lists(st.lists(COORDINATES, min_size=2, max_size=4), min_size=0, max_size=10))
    faces = draw(st.lists(st.lists(st.integers(-12, 12), min_size=3, max_size=4), min_size=0, max_size=8))
    lines = [f"v {' '.join(repr(c) for c in v)}" for v in vertices] + [f"f {' '.join(map(str, f))}" for f in faces]
    return "\n".join(draw(st.permutations(lines))) + "\n"


@FUZZ
@given(text=obj_texts())
def test_a_mesh_file_loads_as_a_solid_or_is_refused_naming_it(tmp_path, text):
    path = tmp_path / "fuzzed.obj"
    path.write_text(text)
    try:
        model = load_object(str(path))
    except InputError as error:
        assert "fuzzed.obj" in str(error)
        return
    vertices, _ = model.mesh()
    assert np.isfinite(vertices).all() and np.ptp(vertices, axis=0).min() > 0


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("push")
    simulate_batch(folder, {}, batch=0, trials=[0], object="box", family="random", seed=3,
                   world=asdict(WorldParams()), noise=asdict(NoiseParams()))
    path = next((folder / "episodes").glob("*.mcap"))
    extract_push(folder / "clean", {"episodes": [path]})
    return path, read_table(folder / "clean" / "tables" / "push_steps.parquet", "push_steps")


DAMAGE = st.one_of(st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
                   st.tuples(st.just("flip"), st.floats(0.0, 1.0)),
                   st.tuples(st.just("junk"), st.floats(0.0, 1.0)))


def damaged(data: bytes, damage) -> bytes:
    kind, where = damage
    at = min(int(where * len(data)), len(data) - 1)
    if kind == "truncate":
        return data[:at]
    if kind == "flip":
        return data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:]
    return data[:at] + bytes(range(64)) + data[at + 64:]


@FUZZ
@given(damage=DAMAGE)
def test_a_damaged_recording_extracts_the_same_or_is_refused_naming_it(tmp_path, recording, damage):
    path, clean = recording
    copy = tmp_path / "damaged.mcap"
    copy.write_bytes(damaged(path.read_bytes(), damage))
    out = tmp_path / "out"
    shutil.rmtree(out, ignore_errors=True)
    try:
        extract_push(out, {"episodes": [copy]}, camera_trials=0)
    except InputError as error:
        assert "damaged.mcap" in str(error)
        return
    steps = read_table(out / "tables" / "push_steps.parquet", "push_steps")
    pd.testing.assert_frame_equal(steps, clean)  # what still reads must be what was recorded


@FUZZ
@given(damage=DAMAGE)
def test_a_damaged_table_reads_the_same_or_is_refused_naming_it(tmp_path, recording, damage):
    _, clean = recording
    path = write_table(clean, tmp_path / "push_steps.parquet", "push_steps")
    path.write_bytes(damaged(path.read_bytes(), damage))
    try:
        read = read_table(path, "push_steps")
    except InputError as error:
        assert "push_steps.parquet" in str(error)
        return
    pd.testing.assert_frame_equal(read, clean)


def test_the_fuzzed_keys_cover_the_world():
    assert {"world.mass_scale", "world.ground_friction", "seed", "trials", "noise.position"} <= set(KEYS)
