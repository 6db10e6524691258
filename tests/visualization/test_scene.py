"""Scene geometry helpers: the support hull and the CoP the viewer draws."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.constraints import center_of_pressure
from wbc.visualization.scene import _world_center_of_pressure, convex_hull_xy


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


@pytest.mark.parametrize("seed", range(5))
def test_hull_is_the_convex_hull(seed):
    """A counter-clockwise, strictly convex polygon of input points containing every input
    point is the convex hull (checked with cross products, not with the hull code)."""
    rng = np.random.default_rng(seed)
    pts = rng.standard_normal((30, 3))
    hull = convex_hull_xy(pts)
    k = len(hull)
    assert k >= 3
    assert all(any(np.array_equal(h, p) for p in pts[:, :2]) for h in hull)
    for i in range(k):
        a, b = hull[i], hull[(i + 1) % k]
        assert _cross(a, b, hull[(i + 2) % k]) > 0  # strictly convex, counter-clockwise
        assert min(_cross(a, b, p) for p in pts[:, :2]) >= -1e-12  # everything inside
    assert np.array_equal(hull[0], min(map(tuple, pts[:, :2])))  # starts at the lowest x


def test_hull_of_degenerate_sets():
    assert convex_hull_xy(np.array([[1.0, 2.0, 0.0]])).tolist() == [[1.0, 2.0]]
    line = np.array([[0.0, 0.0, 0], [2.0, 1.0, 0], [1.0, 0.5, 0], [2.0, 1.0, 5]])
    assert convex_hull_xy(line).tolist() == [[0.0, 0.0], [2.0, 1.0]]
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0, 0]], dtype=float)
    assert convex_hull_xy(square).tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_viewer_cop_is_the_constraint_cop_in_world():
    """One CoP convention: the viewer's point is ``placement.act([x, y, 0])`` of the contact
    frame CoP, and it is where a pure force applied there produces the wrench."""
    rng = np.random.default_rng(3)
    placement = pin.SE3(pin.exp3(rng.standard_normal(3) * 0.3), rng.standard_normal(3))
    point_local = np.array([0.03, -0.01, 0.0])
    force_local = np.array([1.0, -2.0, 50.0])
    # wrench at the frame origin, world axes, of force_local applied at point_local
    force = placement.rotation @ force_local
    torque = placement.rotation @ np.cross(point_local, force_local)
    wrench = np.r_[force, torque]
    np.testing.assert_allclose(center_of_pressure(wrench, placement.rotation), [0.03, -0.01])
    world = _world_center_of_pressure(wrench, placement)
    np.testing.assert_allclose(world, placement.act(point_local), atol=1e-14)
    # below 1 mN of normal force the viewer hides the CoP; the constraint helper gives NaN
    faint = wrench * (0.5e-3 / 50.0)
    assert _world_center_of_pressure(faint, placement) is None
    assert np.isnan(center_of_pressure(faint, placement.rotation, min_normal_force=1e-3)).all()
