import dataclasses

import pytest

from pipeline import config as configlib
from pipeline.configs import DemoConfig, Exp1Config, GraspSimConfig, PushExperimentConfig, PushSimConfig
from schemas.errors import InputError


def test_defaults_resolve_to_the_dataclass_defaults():
    assert configlib.resolve(DemoConfig) == DemoConfig()


def test_overrides_parse_toml_literals_and_reach_into_sections():
    config = configlib.resolve(DemoConfig, overrides=["trials=12", "world.ground_friction=0.6", "object=small_box",
                                                      "world.com_offset=[0.01, 0, 0]", "predictors=['static']"])
    assert config.trials == 12
    assert config.world.ground_friction == 0.6
    assert config.object == "small_box"
    assert config.world.com_offset == (0.01, 0.0, 0.0)
    assert config.predictors == ("static",)


def test_lists_of_bare_words_parse_as_strings_and_numbers_keep_their_type():
    config = configlib.resolve(GraspSimConfig, overrides=["objects=[cylinder, box]", "scales=[1, 1.25]",
                                                          "strategies=[]", "setup.standoff=[0, 0.01]"])
    assert config.objects == ("cylinder", "box")
    assert config.scales == (1.0, 1.25) and config.strategies == ()
    assert config.setup.standoff == (0.0, 0.01)
    assert config.strategies_of("box") == ("box",) and config.strategies_of("cone") == ("spherical",)


def test_toml_file_then_overrides(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("trials = 6\nseed = 3\n[world]\nground_friction = 0.3\n")
    config = configlib.resolve(DemoConfig, path, ["seed=4"])
    assert (config.trials, config.seed, config.world.ground_friction) == (6, 4, 0.3)


def test_int_is_accepted_for_float_but_not_the_reverse():
    assert configlib.resolve(DemoConfig, overrides=["world.restitution=1"]).world.restitution == 1.0
    with pytest.raises(InputError, match="'trials'.*expected int"):
        configlib.resolve(DemoConfig, overrides=["trials=2.5"])


@pytest.mark.parametrize("override, key", [
    ("trails=3", "trails"),
    ("world.friction=0.3", "world.friction"),
    ("trials=many", "trials"),
    ("trials=true", "trials"),
    ("world.com_offset=[0, 0]", "world.com_offset"),
    ("nosuch.section=1", "nosuch"),
    ("object=teapot", "object"),
])
def test_bad_values_name_the_key(override, key):
    with pytest.raises(InputError) as error:
        configlib.resolve(DemoConfig, overrides=[override])
    assert f"'{key}'" in str(error.value)


def test_bad_toml_file_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("trials = = 3")
    with pytest.raises(InputError, match="broken.toml"):
        configlib.resolve(DemoConfig, path)


def test_round_trip_through_the_manifest_dict():
    config = configlib.resolve(DemoConfig, overrides=["world.com_offset=[0.01, 0.0, 0.0]"])
    plain = configlib.to_dict(config)
    assert plain["world"]["com_offset"] == [0.01, 0.0, 0.0]
    assert configlib.resolve_dict(DemoConfig, plain) == config
    assert dataclasses.is_dataclass(configlib.resolve_dict(DemoConfig, plain).world)


def test_overriding_one_key_of_a_section_keeps_the_flows_default_for_the_others():
    from pipeline.configs import TrackExpConfig

    config = configlib.resolve(TrackExpConfig, None, ["camera.width=320", "filter.particles=50"])
    assert config.camera.enabled and config.camera.width == 320  # the flow turns the camera on
    assert config.filter.particles == 50 and config.filter.cue == "edge+hue"


def test_a_section_the_flow_does_not_use_is_not_checked(tmp_path, monkeypatch):
    from pipeline import configs
    from pipeline.configs import GraspRealConfig

    monkeypatch.setattr(configs, "SHARED_DATASETS", tmp_path / "absent")
    config = configlib.resolve(DemoConfig, overrides=["real.skip_bad=true"])  # the demo skips real grasps then
    assert config.real.skip_bad and not config.real.folder().is_dir()
    with pytest.raises(InputError, match="not beside the project") as raised:
        configlib.resolve(GraspRealConfig)
    assert raised.value.field == "path"


@pytest.mark.parametrize("override, key", [("variants=[global]", "variants"), ("variants=[full, flat]", "variants"),
                                           ("experiments=[exp2]", "experiments"), ("folds=100", "folds")])
def test_the_ablation_rejects_what_it_cannot_compare(override, key):
    from pipeline.configs import PushAblationConfig

    with pytest.raises(InputError) as error:
        configlib.resolve(PushAblationConfig, overrides=[override])
    assert error.value.field == key


@pytest.mark.parametrize("flow_config, override, key, words", [
    (DemoConfig, "world.mass_scale=-1", "world.mass_scale", "must be > 0"),
    (DemoConfig, "world.ground_friction=nan", "world.ground_friction", "finite"),
    (DemoConfig, "world.ground_friction=-1", "world.ground_friction", "must be >= 0"),
    (DemoConfig, "world.ground_friction=inf", "world.ground_friction", "finite"),
    (DemoConfig, "world.solver_iterations=-5", "world.solver_iterations", "must be >= 1"),
    (DemoConfig, "camera.fps=0", "camera.fps", "must be >= 1"),
    (DemoConfig, "camera.width=0", "camera.width", "must be >= 1"),
    (DemoConfig, "seed=-1", "seed", "must be >= 0"),
    (DemoConfig, "world.finger_radius=0", "world.finger_radius", "must be > 0"),
    (DemoConfig, "world.finger_radius=1e9", "world.finger_radius", "must be <= 0.1"),
    (DemoConfig, "world.ground_friction=1e300", "world.ground_friction", "must be <= 10"),
    (GraspSimConfig, "world.object_friction=50", "world.object_friction", "must be <= 10"),
    (DemoConfig, "trials=1000000000000", "trials", "must be <= 100000"),
    (GraspSimConfig, "scales=[nan]", "scales[0]", "finite"),
    (GraspSimConfig, "world.object_mass_scale=inf", "world.object_mass_scale", "finite"),
    (GraspSimConfig, "tactile.noise=-2", "tactile.noise", "must be >= 0"),
    (PushSimConfig, "camera_trials=-5", "camera_trials", "must be >= 0"),
    (Exp1Config, "trials=[9,10000000000]", "trials[1]", "must be <= 100000"),
    (PushExperimentConfig, "test_trials=10000000000", "test_trials", "must be <= 100000"),
    (GraspSimConfig, "per_class=-1", "per_class", "must be >= 0"),
    (PushSimConfig, "noise.rotation=1e300", "noise.rotation", "must be <= 3.14159"),
    (PushSimConfig, "noise.position=1e300", "noise.position", "must be <= 0.1"),
    (PushSimConfig, "world.finger_max_force=1e300", "world.finger_max_force", "must be <= 10000"),
    (PushSimConfig, "camera.width=100000", "camera.width", "must be <= 8192"),
])
def test_values_outside_their_physical_range_are_refused_by_key(flow_config, override, key, words):
    with pytest.raises(InputError, match=words) as error:
        configlib.resolve(flow_config, overrides=[override])
    assert error.value.field == key


def test_a_range_bound_is_inclusive_or_not_as_declared():
    assert configlib.resolve(DemoConfig, overrides=["world.ground_friction=0", "seed=0"]).world.ground_friction == 0
    assert configlib.resolve(DemoConfig, overrides=["trials=100000"]).trials == 100_000


def test_a_forward_model_file_dexter_did_not_write_needs_trust(tmp_path):
    from pipeline.configs import TrackConfig

    foreign = tmp_path / "model.joblib"
    foreign.write_bytes(b"any pickle could run code")
    with pytest.raises(InputError, match="trust_model") as error:
        configlib.resolve(TrackConfig, overrides=[f'model="{foreign}"'])
    assert error.value.field == "model"
    assert configlib.resolve(TrackConfig, overrides=[f'model="{foreign}"', "trust_model=true"]).trust_model
