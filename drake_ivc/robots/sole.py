"""The sole polygon (the safe area for the ZMP) as outward half-planes
(docs/method.md §3).

Edge i runs from hull vertex i to vertex i+1 in counter-clockwise order
(seen from above, z up); its outward unit normal n_i and offset d_i describe
the edge line {r : n_i·r = d_i}, and h_i(r) = n_i·r − d_i is the signed
distance of r from it (negative on the sole's side). The ZMP is inside the
sole if and only if max_i h_i < 0.

The thesis's appendix builds (alpha_i, d_i) from line equations y = m x + c,
which picks the wrong side for the lower edges and fails on vertical edges;
here the half-planes come from the convex hull's vertices instead.
"""

from __future__ import annotations

import numpy as np

from drake_ivc.errors import PolygonError


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull_indices(points: np.ndarray) -> list[int]:
    """Andrew's monotone chain; returns the indices of the strict hull
    vertices (collinear points dropped) in counter-clockwise order."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    lower: list[int] = []
    for i in order:
        while len(lower) >= 2 and _cross(points[lower[-2]], points[lower[-1]], points[i]) <= 0:
            lower.pop()
        lower.append(i)
    upper: list[int] = []
    for i in reversed(order):
        while len(upper) >= 2 and _cross(points[upper[-2]], points[upper[-1]], points[i]) <= 0:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


def _checked_points(vertices) -> np.ndarray:
    """The vertices as a (k, 2) array of distinct finite numbers, k ≥ 3."""
    try:
        points = np.array(vertices, dtype=float)
    except (TypeError, ValueError) as e:
        raise PolygonError(f"sole polygon: vertices must be numbers ({e})") from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise PolygonError(
            f"sole polygon: expected a list of [x, y] vertices, got shape {points.shape}"
        )
    if len(points) < 3:
        raise PolygonError(f"sole polygon: needs at least 3 vertices, got {len(points)}")
    if not np.all(np.isfinite(points)):
        raise PolygonError("sole polygon: vertices must be finite numbers")
    k = len(points)
    for i in range(k):
        for j in range(i + 1, k):
            if np.allclose(points[i], points[j], rtol=0.0, atol=1e-12):
                raise PolygonError(
                    f"sole polygon: vertices {i} and {j} repeat the point {points[i].tolist()}"
                )
    return points


def _counter_clockwise_hull(points) -> list[int]:
    """The vertex indices in counter-clockwise order from vertex 0, if the
    polygon is strictly convex and listed in order around its boundary."""
    k = len(points)
    hull = convex_hull_indices(points)
    if len(hull) != k:
        missing = sorted(set(range(k)) - set(hull))
        raise PolygonError(
            "sole polygon is not convex: vertices "
            + ", ".join(f"{i} {points[i].tolist()}" for i in missing)
            + " are not corners of its convex hull"
        )
    # The listed order must trace the hull (either direction); otherwise the
    # listed polygon is self-intersecting.
    start = hull.index(0)
    ccw = hull[start:] + hull[:start]
    cw = [ccw[0]] + ccw[:0:-1]
    if list(range(k)) not in (ccw, cw):
        raise PolygonError(
            "sole polygon is not convex: its vertices, in the order given, "
            "do not trace the boundary of their convex hull (self-intersecting)"
        )
    return ccw


def _clip(points: np.ndarray, n: np.ndarray, d: float) -> np.ndarray:
    """The convex polygon ``points`` cut by the half-plane n·r ≤ d
    (Sutherland–Hodgman), counter-clockwise kept."""
    out = []
    for a, b in zip(points, np.roll(points, -1, axis=0), strict=True):
        ha, hb = a @ n - d, b @ n - d
        if ha <= 0.0:
            out.append(a)
        if ha * hb < 0.0:
            out.append(a + (b - a) * (ha / (ha - hb)))
    return np.array(out)


class SolePolygon:
    """A strictly convex sole polygon in the ground (world) xy plane.

    Args:
        vertices: (k, 2) vertex list, in order around the boundary, either
            orientation. Every vertex must be a corner of the convex hull.
        p_WAnkle_xy: if given, the ankle's projection, which must lie strictly
            inside the polygon.
    """

    def __init__(self, *, vertices, p_WAnkle_xy=None):
        points = _checked_points(vertices)
        ccw = _counter_clockwise_hull(points)
        #: (k, 2) vertices in counter-clockwise order, starting at the first given.
        self.vertices = points[ccw]
        #: Indices into the given vertex list, matching ``vertices``.
        self.given_index = np.array(ccw)
        edges = np.roll(self.vertices, -1, axis=0) - self.vertices
        lengths = np.linalg.norm(edges, axis=1)
        #: (k, 2) outward unit normals n_i; for CCW order, n = (dy, −dx)/|e|.
        self.normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / lengths[:, None]
        #: (k,) offsets d_i with edge i = {r : n_i·r = d_i}.
        self.offsets = np.einsum("ij,ij->i", self.normals, self.vertices)
        self._corners: dict[tuple[int, int], tuple[int, bool]] = {}
        #: (k + 1, 3): rows (n_i, −d_i), then (0, 0, 1). Applied to the ZMP's
        #: stacked (N, D) they give D·h_i and D (the switch's decide).
        self.edge_rows = np.vstack(
            [np.column_stack([self.normals, -self.offsets]), [0.0, 0.0, 1.0]]
        )
        if p_WAnkle_xy is not None:
            h = self.h(np.asarray(p_WAnkle_xy, dtype=float))
            if not np.max(h) < 0.0:
                raise PolygonError(
                    f"sole polygon does not contain the ankle's projection "
                    f"{np.asarray(p_WAnkle_xy).tolist()} (distance outside edge "
                    f"{int(np.argmax(h))}: {np.max(h):.4g} m)"
                )

    @property
    def num_edges(self) -> int:
        return len(self.vertices)

    def inset(self, margin_m: float) -> SolePolygon:
        """The polygon of the points at least margin_m inside every edge: the
        half-planes n_i·r ≤ d_i − margin_m intersected (an edge shorter than
        the inset can vanish). Raises PolygonError when nothing is left."""
        if margin_m <= 0.0:
            return self
        points = self.vertices
        for n, d in zip(self.normals, self.offsets - margin_m, strict=True):
            points = _clip(points, n, d)
            if len(points) < 3:
                raise PolygonError(f"the sole inset by {margin_m} m is empty")
        # Vertices closer than 1e-9 m merge (a vanished edge's two ends).
        kept = [points[0]]
        for point in points[1:]:
            if np.linalg.norm(point - kept[-1]) > 1e-9:
                kept.append(point)
        if np.linalg.norm(kept[-1] - kept[0]) <= 1e-9:
            kept.pop()
        return SolePolygon(vertices=np.array(kept))

    def h(self, p_WZmp_xy) -> np.ndarray:
        """Signed distances h_i(r) = n_i·r − d_i from every edge: shape (k,)
        for one point (2,), (m, k) for m points (m, 2)."""
        return np.asarray(p_WZmp_xy, dtype=float) @ self.normals.T - self.offsets

    def contains(self, p_xy, *, tolerance: float = 0.0) -> bool:
        return bool(np.max(self.h(p_xy)) <= tolerance)

    def edge_vertices(self, i: int) -> tuple[int, int]:
        """Indices of the two vertices that bound edge i."""
        return i, (i + 1) % self.num_edges

    def are_adjacent(self, i: int, j: int) -> bool:
        k = self.num_edges
        return (i - j) % k in (1, k - 1)

    def corner(self, i: int, j: int) -> tuple[int, bool]:
        """The sole vertex that stands for "the intersection of edges i and j".

        The thesis intersects the two edge lines; that is a vertex of the sole
        only when the edges are adjacent. Rule: the shared vertex when they are
        adjacent; otherwise the sole vertex nearest the lines' intersection (or,
        for parallel lines, the nearer end of edge i to edge j's line). Returns
        (vertex index, adjacent).
        """
        key = (i, j)
        if key not in self._corners:  # a pure function of the fixed polygon
            self._corners[key] = self._corner(i, j)
        return self._corners[key]

    def _corner(self, i: int, j: int) -> tuple[int, bool]:
        k = self.num_edges
        if i == j:
            raise ValueError("corner(): the two edges must differ")
        if (j - i) % k == 1:
            return j, True
        if (i - j) % k == 1:
            return i, True
        N = np.vstack([self.normals[i], self.normals[j]])
        if abs(np.linalg.det(N)) < 1e-12:
            a, b = self.edge_vertices(i)
            ha = abs(self.h(self.vertices[a])[j])
            hb = abs(self.h(self.vertices[b])[j])
            return (a if ha <= hb else b), False
        p = np.linalg.solve(N, np.array([self.offsets[i], self.offsets[j]]))
        nearest = int(np.argmin(np.linalg.norm(self.vertices - p, axis=1)))
        return nearest, False

    def vertex_edges(self, v: int) -> tuple[int, int]:
        """The two edges that meet at vertex v (previous, next)."""
        return (v - 1) % self.num_edges, v

    def area_centroid(self) -> np.ndarray:
        """Area centroid (shoelace formula)."""
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        c = x * yn - xn * y
        area = 0.5 * np.sum(c)
        return np.array([np.sum((x + xn) * c), np.sum((y + yn) * c)]) / (6.0 * area)
