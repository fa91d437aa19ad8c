import cv2
import numpy as np
import pytest

from stages.common import se3
from stages.push.objects import load_object
from stages.track.appearance import appearance_of
from stages.track.observation import edge_scores, hue_scores, image_cues, learn_hue, project, scores


def test_projection_agrees_with_opencv(box_at_rest):
    _, T, camera, _ = box_at_rest
    points = np.random.default_rng(0).uniform(-0.1, 0.1, size=(20, 3))
    uv, depth = project(camera, T[None], points)
    T_camera_object = se3.inverse(camera.T_world_camera) @ T
    rvec, _ = cv2.Rodrigues(T_camera_object[:3, :3])
    expected, _ = cv2.projectPoints(points, rvec, T_camera_object[:3, 3], camera.K, None)
    np.testing.assert_allclose(uv[0], expected[:, 0], atol=1e-9)
    assert np.all(depth > 0)


def test_box_edges_are_its_twelve_creases_and_a_cylinder_adds_silhouettes():
    box = appearance_of(load_object("box"), edge_spacing=0.01)
    assert box.edge_crease.all()
    assert len(box.edge_points) == 4 * (20 + 12 + 10)  # 4 edges each along 0.2, 0.12, 0.1 m
    cylinder = appearance_of(load_object("cylinder"), segments=24)
    assert (~cylinder.edge_crease).sum() > 0 and cylinder.edge_crease.sum() > 0
    outward = np.einsum("si,si->s", box.surface_normals, box.surface_points)
    assert np.all(outward > 0)


@pytest.mark.parametrize("axis, offsets", [(3, [-0.01, -0.005, 0.005, 0.01]), (4, [-0.01, 0.01]),
                                           (2, [-0.1, -0.05, 0.05, 0.1])])
def test_the_match_peaks_at_the_true_pose(box_at_rest, axis, offsets):
    model, T, camera, image = box_at_rest
    cues = image_cues(image, 1.0)
    appearance = learn_hue(appearance_of(model), camera, cues, T)
    moved = np.stack([T] + [T @ se3.from_euler6(np.eye(6)[axis] * d) for d in offsets])
    for score in (edge_scores, hue_scores):
        values = score(appearance, camera, cues, moved)
        assert np.argmax(values) == 0, (score.__name__, values)
    both = scores(appearance, camera, cues, moved)
    assert both[0] > 0.85 and np.all(both[1:] < both[0] - 0.02)


def test_hue_is_learned_only_where_the_object_is_seen(box_at_rest):
    model, T, camera, image = box_at_rest
    appearance = learn_hue(appearance_of(model), camera, image_cues(image, 1.0), T)
    seen = ~np.isnan(appearance.surface_hue)
    assert 0.2 < seen.mean() < 0.8  # the faces turned towards the camera
    bottom = appearance.surface_normals[:, 2] < -0.9
    assert not seen[bottom].any()
    assert hue_scores(appearance_of(model), camera, image_cues(image, 1.0), T[None])[0] == 0.0


def test_an_unknown_cue_is_refused(box_at_rest):
    model, T, camera, image = box_at_rest
    with pytest.raises(ValueError, match="unknown cue"):
        scores(appearance_of(model), camera, image_cues(image, 1.0), T[None], cue="depth")
