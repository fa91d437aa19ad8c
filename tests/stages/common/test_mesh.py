import numpy as np

from stages.common.mesh import edge_faces, face_normals, feature_edges
from stages.push.objects import load_object


def test_a_box_draws_its_twelve_edges_and_not_its_diagonals():
    vertices, faces = load_object("box").mesh()
    pairs, first, second = edge_faces(faces)
    assert len(pairs) == 18 and np.all(second >= 0)  # 12 edges and 6 face diagonals, all closed
    assert len(feature_edges(vertices, faces)) == 12


def test_an_open_mesh_keeps_its_rim_and_normals_follow_the_vertex_order():
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    faces = np.array([[0, 1, 2], [1, 3, 2]])  # a flat square: its diagonal is no feature
    assert sorted(map(tuple, feature_edges(vertices, faces))) == [(0, 1), (0, 2), (1, 3), (2, 3)]
    np.testing.assert_allclose(face_normals(vertices, faces), [[0, 0, 1], [0, 0, 1]])
