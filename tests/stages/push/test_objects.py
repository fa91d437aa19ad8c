from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.push.objects import BUILTIN, load_object, polyflap

WEDGE = Path(__file__).parents[3] / "datasets" / "objects" / "wedge.obj"


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_builtin_objects_sample_inside_their_bounding_box(name):
    model = load_object(name)
    points = model.sample_points(500, np.random.default_rng(0))
    assert points.shape == (500, 3)
    assert np.all(np.abs(points) <= model.half_extents() + 1e-12)
    assert model.rest_height() > 0


def test_polyflap_is_two_square_flanges_at_its_angle():
    model = polyflap(flange=0.1, thickness=0.004, angle_deg=90.0)
    assert np.allclose(model.half_extents(), [0.051, 0.05, 0.051])  # centred L of 0.104 x 0.1 x 0.104
    base, raised = model.parts
    # The raised flange's normal is horizontal and at right angles to the base flange's normal.
    assert np.isclose(abs(base.T_object_part[:3, 2] @ raised.T_object_part[:3, 2]), 0.0, atol=1e-12)
    opened = polyflap(angle_deg=120.0)
    cosine = opened.parts[0].T_object_part[:3, 0] @ opened.parts[1].T_object_part[:3, 0]
    assert np.isclose(cosine, np.cos(np.radians(120.0)))


def test_mesh_volume_samples_stay_inside_the_hull(tmp_path):
    path = tmp_path / "cube.obj"
    corners = [(x, y, z) for x in (0, 1) for y in (0, 2) for z in (0, 3)]
    path.write_text("\n".join(f"v {x} {y} {z}" for x, y, z in corners)
                    + "\nf 1 2 4 3\nf 5 6 8 7\nf 1 2 6 5\nf 3 4 8 7\nf 1 3 7 5\nf 2 4 8 6\n")
    model = load_object(str(path))
    assert np.allclose(model.half_extents(), [0.5, 1.0, 1.5])  # re-centred on its bounding box
    points = model.sample_points(200, np.random.default_rng(1))
    assert np.all(np.abs(points) <= [0.5, 1.0, 1.5])
    assert np.isclose(model.parts[0].volume(), 6.0)


def test_a_mesh_object_has_its_mass_at_its_hull_centroid():
    wedge = load_object(str(WEDGE))  # right triangle, legs 0.16 x 0.10 m, 0.06 m high
    corners = np.array([[-0.08, -0.05], [0.08, -0.05], [-0.08, 0.05]])
    assert np.allclose(wedge.centre_of_mass(), [*corners.mean(axis=0), 0.0])
    assert np.allclose(wedge.centre_of_mass(), wedge.sample_points(20000, np.random.default_rng(0)).mean(axis=0),
                       atol=2e-3)
    assert np.allclose(load_object("box").centre_of_mass(), 0.0)


def test_urdf_object_keeps_its_mass_and_mesh():
    model = load_object(f"{pybullet_data.getDataPath()}/duck_vhacd.urdf")
    assert model.mass == pytest.approx(0.1)
    assert model.urdf is not None
    assert 0.02 < model.rest_height() < 0.05


@pytest.mark.parametrize("content, field", [(None, "object"), ("v 0 0 0\nf 1 2 3\n", "object"),
                                            ("v a b c\n", "object")])
def test_unloadable_mesh_is_an_input_error_naming_the_file(tmp_path, content, field):
    path = tmp_path / "thing.obj"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError) as error:
        load_object(str(path))
    assert "thing.obj" in str(error.value) and error.value.field == field


CUBE = "".join(f"v {x} {y} {z}\n" for x in (0, 0.1) for y in (0, 0.1) for z in (0, 0.1)) + "f 1 2 3\nf 5 6 7 8\n"


@pytest.mark.parametrize("content, words", [
    (CUBE.replace("v 0 0 0\n", "v 0 nan 0\n"), "not a finite number"),
    (CUBE.replace("v 0 0 0\n", "v 0 0\n"), "vertex 1 has 2 coordinates"),
    (CUBE.replace("0.1", "1e30"), "across"),
    (CUBE.replace("0.1", "100"), "in millimetres"),
    (CUBE.replace("v 0.1 0.1 0.1", "v 0.1 0.1 0").replace("v 0 0 0.1", "v 0 0 0").replace(
        "v 0 0.1 0.1", "v 0 0.1 0").replace("v 0.1 0 0.1", "v 0.1 0 0"), "flat"),
])
def test_a_mesh_no_solid_could_have_is_refused_naming_the_file(tmp_path, content, words):
    path = tmp_path / "thing.obj"
    path.write_text(content)
    with pytest.raises(InputError, match=words) as error:
        load_object(str(path))
    assert str(error.value).count("thing.obj") == 1  # named once, in one line


INERTIA = '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>'


@pytest.mark.parametrize("inertial, field", [
    (f'<inertial><mass/>{INERTIA}</inertial>', "inertial/mass/value"),
    (f'<inertial><mass value="-1"/>{INERTIA}</inertial>', "inertial/mass/value"),
    (f'<inertial><mass value="0.2"/>{INERTIA}</inertial>', None),
    (f'<inertial><origin xyz="0 0 nan"/><mass value="0.2"/>{INERTIA}</inertial>', "inertial/origin/xyz"),
    (f'<inertial><origin xyz="0 0 0.5"/><mass value="0.2"/>{INERTIA}</inertial>', "inertial/origin/xyz"),
    (f'<inertial><origin xyz="0 0 0" rpy="0 0"/><mass value="0.2"/>{INERTIA}</inertial>', "inertial/origin/rpy"),
    (f'<inertial><origin xyz="0.01 0 0"/><mass value="0.2"/>{INERTIA}</inertial>', None),
    ('<inertial><mass value="0.2"/></inertial>', "inertial/inertia"),  # pybullet refuses to load it
    (f'<inertial>{INERTIA}</inertial>', "inertial/mass"),
    ('', "inertial"),  # pybullet would give it 1 kg
    (f'<inertial><mass value="0.2"/>{INERTIA.replace("1e-4", "nan", 1)}</inertial>', "inertial/inertia/ixx"),
])
def test_a_urdf_needs_a_whole_inertial_with_a_positive_mass(tmp_path, inertial, field):
    (tmp_path / "cube.obj").write_text(CUBE)
    path = tmp_path / "cube.urdf"
    path.write_text(f'<robot name="cube"><link name="base">{inertial}'
                    '<visual><geometry><mesh filename="cube.obj"/></geometry></visual></link></robot>')
    if field is None:  # what the check accepts, pybullet loads
        assert load_object(str(path)).mass == pytest.approx(0.2)
        client = pybullet.connect(pybullet.DIRECT)
        try:
            body = pybullet.loadURDF(str(path), physicsClientId=client)
            assert pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0] == pytest.approx(0.2)
        finally:
            pybullet.disconnect(client)
        return
    with pytest.raises(InputError) as error:
        load_object(str(path))
    assert error.value.field == field and "cube.urdf" in str(error.value)


@pytest.mark.parametrize("spec", ["polyflap:nan", "polyflap:1e9", "polyflap:x", "polyflap:5", "polyflap:inf"])
def test_a_polyflap_angle_outside_what_folds_is_refused(spec):
    assert load_object("polyflap:75").name == "polyflap:75"
    with pytest.raises(InputError, match="between 10 and 170") as error:
        load_object(spec)
    assert error.value.field == "object"


def test_unknown_name_lists_the_builtin_objects():
    with pytest.raises(InputError, match="polyflap"):
        load_object("teapot")


def test_mesh_faces_point_outwards():
    for name in ("box", "cylinder"):
        vertices, faces = load_object(name).mesh()
        a, b, c = (vertices[faces[:, i]] for i in range(3))
        normals = np.cross(b - a, c - a)
        centres = (a + b + c) / 3.0
        assert np.all(np.einsum("ij,ij->i", normals, centres) > 0), name


def test_object_transforms_compose_with_se3():
    model = load_object("box")
    T = se3.from_euler6(np.array([0.1, 0.2, 0.3, 1.0, 2.0, 3.0]))
    points = se3.transform_points(T, model.sample_points(10, np.random.default_rng(2)))
    assert np.all(np.linalg.norm(points - T[:3, 3], axis=1) <= np.linalg.norm(model.half_extents()) + 1e-12)
