"""The sole polygon's half-planes against independent geometry."""

import numpy as np
import pytest

from drake_ivc.errors import PolygonError
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import THESIS_SOLE_POLYGON


def test_half_planes_contain_every_vertex_and_pass_through_their_edge(sole):
    for i in range(sole.num_edges):
        a, b = sole.edge_vertices(i)
        h = sole.h(sole.vertices)
        assert h[a, i] == pytest.approx(0.0, abs=1e-15)
        assert h[b, i] == pytest.approx(0.0, abs=1e-15)
    # Every other vertex strictly inside each half-plane (strict convexity).
    h = np.array([sole.h(v) for v in sole.vertices])
    for i in range(sole.num_edges):
        others = [k for k in range(sole.num_edges) if k not in sole.edge_vertices(i)]
        assert np.all(h[others, i] < -1e-6)


def test_normals_point_outward(sole):
    centroid = sole.vertices.mean(axis=0)
    for i in range(sole.num_edges):
        midpoint = sole.vertices[list(sole.edge_vertices(i))].mean(axis=0)
        assert sole.normals[i] @ (midpoint - centroid) > 0
        pushed = midpoint + 1e-4 * sole.normals[i]
        assert sole.h(pushed)[i] == pytest.approx(1e-4, rel=1e-9)
        assert not sole.contains(pushed)
        assert sole.contains(midpoint - 1e-4 * sole.normals[i])


def test_vertical_and_lower_edges_get_the_right_side(sole):
    # The thesis's y = m x + c formula fails here: the heel edge is vertical
    # (x = −0.05) and the lower edges need normals with negative y.
    heel = [i for i in range(sole.num_edges) if np.allclose(sole.normals[i], [-1.0, 0.0])]
    assert len(heel) == 1
    assert sole.offsets[heel[0]] == pytest.approx(0.05)
    assert sole.contains([0.0, -0.04]) and not sole.contains([0.0, -0.046])


def test_area_centroid_against_triangle_fan(sole):
    v = sole.vertices
    areas, centroids = [], []
    for k in range(1, len(v) - 1):
        tri = np.array([v[0], v[k], v[k + 1]])
        e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
        areas.append(0.5 * abs(e1[0] * e2[1] - e1[1] * e2[0]))
        centroids.append(tri.mean(axis=0))
    expected = np.average(centroids, axis=0, weights=areas)
    np.testing.assert_allclose(sole.area_centroid(), expected, atol=1e-15)
    # The model file writes the foot's mass at this x (sdf/two_dof_pendulum.sdf).
    assert sole.area_centroid()[0] == pytest.approx(0.069696, abs=1e-6)


def test_given_order_and_reverse_order_give_the_same_half_planes(sole):
    reverse = SolePolygon(vertices=THESIS_SOLE_POLYGON[::-1])
    assert {tuple(np.round(n, 12)) for n in reverse.normals} == {
        tuple(np.round(n, 12)) for n in sole.normals
    }


@pytest.mark.parametrize(
    "vertices, message",
    [
        ([[0, 0], [1, 0]], "at least 3"),
        ([[-1, -1], [1, -1], [0.0, -0.5], [1, 1], [-1, 1]], "not convex"),
        ([[-1, -1], [1, 1], [1, -1], [-1, 1]], "self-intersecting"),
        ([[-1, -1], [1, -1], [1, -1], [-1, 1]], "repeat"),
        ([[1, 1], [2, 1], [2, 2]], "does not contain the ankle"),
        ([[-1, -1], [0, -1], [1, -1], [0, 1]], "not convex"),
        ([[-1, -1], [1, float("nan")], [0, 1]], "finite"),
    ],
)
def test_bad_polygons_are_rejected_with_a_named_reason(vertices, message):
    with pytest.raises(PolygonError, match=message):
        SolePolygon(vertices=vertices, p_WAnkle_xy=[0.0, 0.0])


def test_corner_rule(sole):
    k = sole.num_edges
    for i in range(k):
        j = (i + 1) % k
        assert sole.corner(i, j) == (j, True)
        assert sole.corner(j, i) == (j, True)
        assert set(sole.vertex_edges(j)) == {i, j}
    # Non-adjacent: the vertex nearest the two lines' intersection, found here
    # by brute force over the sole's vertices.
    count = 0
    for i in range(k):
        for j in range(k):
            if i == j or sole.are_adjacent(i, j):
                continue
            N = np.vstack([sole.normals[i], sole.normals[j]])
            if abs(np.linalg.det(N)) < 1e-9:
                continue
            p = np.linalg.lstsq(N, [sole.offsets[i], sole.offsets[j]], rcond=None)[0]
            distances = [np.hypot(*(v - p)) for v in sole.vertices]
            vertex, adjacent = sole.corner(i, j)
            assert not adjacent
            assert distances[vertex] == pytest.approx(min(distances), abs=1e-12)
            count += 1
    assert count > 0


def test_a_soles_least_width_and_the_sole_frames_turn(rng):
    """upright.least_width against a rectangle's and a rotated rectangle's
    short side; rotation_to takes z to each axis asked (and any vector)."""
    from pydrake.math import RotationMatrix

    from drake_ivc.robots.upright import least_width, rotation_to

    for angle in (0.0, 0.3, 1.2):
        R = RotationMatrix.MakeZRotation(angle).matrix()[:2, :2]
        rectangle = np.array([[0, 0], [0.2, 0], [0.2, 0.05], [0, 0.05]]) @ R.T
        assert least_width(rectangle) == pytest.approx(0.05, abs=1e-12)
    assert least_width(np.zeros((2, 2))) == 0.0
    for up in (*np.eye(3), *-np.eye(3), rng.normal(size=3)):
        R_FS = rotation_to(up).matrix()
        np.testing.assert_allclose(R_FS[:, 2], up / np.linalg.norm(up), atol=1e-12)
        np.testing.assert_allclose(R_FS.T @ R_FS, np.eye(3), atol=1e-12)
