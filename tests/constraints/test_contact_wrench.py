"""Contact-wrench constraints against wrenches built from point forces on the sole."""

import math

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.constraints import ContactWrenchConstraint, Equality, Inequality, center_of_pressure
from wbc.exceptions import InvalidParameter
from wbc.model.robot import ContactSurface

TOL = 1e-10

# An off-centre, asymmetric sole (so that x/y and min/max mix-ups show).
SOLE = ContactSurface(
    name="test_sole",
    frame="test_sole",
    frame_id=0,
    x_range=(-0.04, 0.12),
    y_range=(-0.025, 0.035),
    friction=0.5,
    torsional_friction=0.02,
)


@pytest.fixture(scope="module")
def icub_sole():
    return wbc.load_robot("icub", geometry=False).contact("l_sole")


def random_rotation(rng):
    return pin.exp3(rng.standard_normal(3))


def shrunk_point(rng, contact, margin):
    (x0, x1), (y0, y1) = contact.x_range, contact.y_range
    return np.array(
        [rng.uniform(x0 + margin, x1 - margin), rng.uniform(y0 + margin, y1 - margin), 0]
    )


def wrench_from_point_forces(points, forces):
    """w = (Σ f_i, Σ p_i × f_i) at the frame origin."""
    f = np.sum(forces, axis=0)
    tau = np.sum([np.cross(p, fi) for p, fi in zip(points, forces, strict=True)], axis=0)
    return np.concatenate([f, tau])


def force_in_inscribed_cone(rng, mu, facets, fz):
    """A force with normal fz and tangential part inside the disk of radius μ cos(π/n) fz."""
    radius = 0.999 * mu * math.cos(math.pi / facets) * fz * math.sqrt(rng.uniform())
    angle = rng.uniform(0, 2 * math.pi)
    return np.array([radius * math.cos(angle), radius * math.sin(angle), fz])


def rows_of_kind(G):
    """Classify rows by which wrench components they involve (not by their position)."""
    nz = np.abs(G) > 1e-14
    kinds = []
    for row in nz:
        fx, fy, fz, tx, ty, tz = row
        if fz and not (fx or fy or tx or ty or tz):
            kinds.append("normal")
        elif (fx or fy) and not (tx or ty or tz):
            kinds.append("friction")
        elif ty and not (fx or fy or tx or tz):
            kinds.append("cop_x")
        elif tx and not (fx or fy or ty or tz):
            kinds.append("cop_y")
        elif tz and not (fx or fy or tx or ty):
            kinds.append("torsion")
        else:
            kinds.append("other")
    return np.array(kinds)


@pytest.mark.parametrize("facets", [4, 6, 8, 16])
@pytest.mark.parametrize("sole", ["synthetic", "icub"])
def test_wrench_of_admissible_point_forces_satisfies_every_row(facets, sole, icub_sole):
    """Forces inside the inscribed cone, f_z > f_min, applied inside the shrunk sole.

    Friction, unilateral and CoP rows hold by convexity. Torsion is not implied by point
    forces with tangential parts, so it is compared with |τ_z| ≤ μ_t f_z computed here.
    """
    contact = SOLE if sole == "synthetic" else icub_sole
    rng = np.random.default_rng(facets)
    margin, fmin = 0.004, 5.0
    cons = ContactWrenchConstraint(
        contact, facets=facets, min_normal_force=fmin, cop_margin=margin
    )
    G, h = cons.G_local, cons.upper
    kinds = rows_of_kind(G)
    assert sorted(set(kinds)) == ["cop_x", "cop_y", "friction", "normal", "torsion"]
    assert (kinds == "friction").sum() == facets
    n_torsion_violations = 0
    for _ in range(200):
        k = rng.integers(1, 6)
        points = [shrunk_point(rng, contact, margin) for _ in range(k)]
        forces = [
            force_in_inscribed_cone(rng, contact.friction, facets, rng.uniform(fmin / k, 100))
            for _ in range(k)
        ]
        w = wrench_from_point_forces(points, forces)
        if w[2] < fmin:
            continue
        slack = G @ w - h
        assert np.all(slack[kinds != "torsion"] <= TOL)
        torsion_ok = abs(w[5]) <= contact.torsional_friction * w[2]
        assert np.all(slack[kinds == "torsion"] <= TOL) == torsion_ok
        n_torsion_violations += not torsion_ok
    # Pure normal forces plus an admissible free torque satisfy every row.
    for _ in range(100):
        points = [shrunk_point(rng, contact, margin) for _ in range(3)]
        forces = [np.array([0, 0, rng.uniform(fmin, 80)]) for _ in range(3)]
        w = wrench_from_point_forces(points, forces)
        w[5] = rng.uniform(-1, 1) * contact.torsional_friction * w[2]
        assert np.all(G @ w - h <= TOL)
    assert n_torsion_violations > 0  # the torsion branch above was exercised


def test_friction_pyramid_is_inscribed_in_the_coulomb_cone():
    """Vertices of the pyramid are on the cone (radius μ f_z), facets at μ cos(π/n) f_z."""
    facets, fz, mu = 6, 50.0, SOLE.friction
    cons = ContactWrenchConstraint(SOLE, facets=facets, min_normal_force=0.0, cop_margin=0.0)
    G, h = cons.G_local, cons.upper
    fric = rows_of_kind(G) == "friction"
    for i in range(facets):
        th_facet = 2 * math.pi * i / facets
        th_vertex = th_facet + math.pi / facets
        for th, radius in ((th_vertex, mu * fz), (th_facet, mu * math.cos(math.pi / facets) * fz)):
            inside = np.array([0.999 * radius * math.cos(th), 0.999 * radius * math.sin(th), fz])
            outside = np.array([1.001 * radius * math.cos(th), 1.001 * radius * math.sin(th), fz])
            assert np.all(G[fric] @ np.r_[inside, 0, 0, 0] - h[fric] <= TOL)
            assert np.any(G[fric] @ np.r_[outside, 0, 0, 0] - h[fric] > 0)


@pytest.mark.parametrize(
    ("where", "kind"),
    [
        ("x_max", "cop_x"),
        ("x_min", "cop_x"),
        ("y_max", "cop_y"),
        ("y_min", "cop_y"),
    ],
)
def test_cop_outside_the_shrunk_sole_violates_exactly_its_row(where, kind):
    margin = 0.005
    cons = ContactWrenchConstraint(SOLE, min_normal_force=1.0, cop_margin=margin)
    (x0, x1), (y0, y1) = SOLE.x_range, SOLE.y_range
    p = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    delta = 1e-4
    axis, bound = {
        "x_max": (0, x1 - margin + delta),
        "x_min": (0, x0 + margin - delta),
        "y_max": (1, y1 - margin + delta),
        "y_min": (1, y0 + margin - delta),
    }[where]
    p[axis] = bound
    w = wrench_from_point_forces([p], [np.array([0.0, 0.0, 40.0])])
    slack = cons.G_local @ w - cons.upper
    violated = np.flatnonzero(slack > 0)
    assert violated.size == 1
    assert rows_of_kind(cons.G_local)[violated[0]] == kind
    np.testing.assert_allclose(slack[violated[0]], delta * 40.0, rtol=1e-9)
    # On the shrunk edge itself the row is active, not violated.
    p[axis] = bound - math.copysign(delta, bound - [(x0 + x1) / 2, (y0 + y1) / 2][axis])
    w = wrench_from_point_forces([p], [np.array([0.0, 0.0, 40.0])])
    assert np.all(cons.G_local @ w - cons.upper <= TOL)


def test_tangential_force_beyond_the_cone_violates_a_friction_row():
    cons = ContactWrenchConstraint(SOLE, facets=8)
    rng = np.random.default_rng(3)
    kinds = rows_of_kind(cons.G_local)
    for _ in range(50):
        fz = rng.uniform(20, 100)
        angle = rng.uniform(0, 2 * math.pi)
        ft = 1.01 * SOLE.friction * fz  # beyond the Coulomb cone, hence beyond the pyramid
        w = np.array([ft * math.cos(angle), ft * math.sin(angle), fz, 0, 0, 0])
        violated = set(kinds[np.flatnonzero(cons.G_local @ w - cons.upper > 0)])
        assert violated == {"friction"}


@pytest.mark.parametrize("fz", [-20.0, 0.0, 9.9])
def test_normal_force_below_the_minimum_violates_the_unilateral_row(fz):
    cons = ContactWrenchConstraint(SOLE, min_normal_force=10.0)
    kinds = rows_of_kind(cons.G_local)
    w = np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0])
    slack = cons.G_local @ w - cons.upper
    (row,) = np.flatnonzero(kinds == "normal")
    np.testing.assert_allclose(slack[row], 10.0 - fz)
    assert slack[row] > 0
    w[2] = 10.0
    assert np.all(cons.G_local @ w - cons.upper <= TOL)


def test_torsion_beyond_the_limit_violates_a_torsion_row():
    cons = ContactWrenchConstraint(SOLE)
    kinds = rows_of_kind(cons.G_local)
    fz = 60.0
    for sign in (1, -1):
        w = np.array([0, 0, fz, 0, 0, sign * 1.01 * SOLE.torsional_friction * fz])
        violated = np.flatnonzero(cons.G_local @ w - cons.upper > 0)
        assert violated.size == 1 and kinds[violated[0]] == "torsion"


def test_world_matrix_gives_the_local_verdict_on_the_rotated_wrench(icub_sole):
    rng = np.random.default_rng(7)
    cons = ContactWrenchConstraint(icub_sole, facets=6)
    n_in = n_out = 0
    for _ in range(200):
        rot = random_rotation(rng)
        # Random local wrench near the admissible set, so that both verdicts occur.
        fz = rng.uniform(-5, 80)
        w_local = np.r_[rng.normal(0, 0.25 * abs(fz), 2), fz, rng.normal(0, 0.03 * abs(fz), 3)]
        w_world = np.r_[rot @ w_local[:3], rot @ w_local[3:]]
        g_world = cons.world_matrix(rot)
        np.testing.assert_allclose(g_world @ w_world, cons.G_local @ w_local, atol=1e-10)
        verdict_local = bool(np.all(cons.G_local @ w_local <= cons.upper))
        assert bool(np.all(g_world @ w_world <= cons.upper + 1e-10)) == verdict_local
        n_in += verdict_local
        n_out += not verdict_local
        out = np.full((cons.n_rows, 6), np.nan)
        assert cons.world_matrix(rot, out=out) is out
        np.testing.assert_array_equal(out, g_world)
    assert n_in > 10 and n_out > 10


def test_center_of_pressure_is_the_point_of_application():
    rng = np.random.default_rng(11)
    for _ in range(100):
        rot = random_rotation(rng)
        p = np.r_[rng.uniform(-0.1, 0.1, 2), 0.0]  # in the sole plane
        f_local = np.r_[rng.normal(0, 10, 2), rng.uniform(1, 100)]
        tau_local = np.cross(p, f_local)
        w_world = np.r_[rot @ f_local, rot @ tau_local]
        np.testing.assert_allclose(center_of_pressure(w_world, rot), p[:2], atol=1e-12)


def test_center_of_pressure_of_several_normal_forces_is_their_weighted_mean():
    rng = np.random.default_rng(12)
    points = [np.r_[rng.uniform(-0.1, 0.1, 2), 0.0] for _ in range(4)]
    fz = rng.uniform(1, 50, 4)
    w = wrench_from_point_forces(points, [np.array([0, 0, f]) for f in fz])
    expected = np.average(np.array(points)[:, :2], axis=0, weights=fz)
    np.testing.assert_allclose(center_of_pressure(w, np.eye(3)), expected, atol=1e-14)


@pytest.mark.parametrize("fz", [0.0, -10.0])
def test_center_of_pressure_without_normal_force_is_nan(fz):
    assert np.all(np.isnan(center_of_pressure(np.array([1, 0, fz, 0, 0, 0.0]), np.eye(3))))


def test_rows_count_matches_the_matrix():
    for facets in (4, 5, 12):
        cons = ContactWrenchConstraint(SOLE, facets=facets)
        assert cons.G_local.shape == (cons.n_rows, 6)
        assert cons.upper.shape == (cons.n_rows,)
        local = cons.local()
        assert isinstance(local, Inequality)
        np.testing.assert_array_equal(local.G, cons.G_local)


# ---------------------------------------------------------------- records
def test_records_residual_and_violation():
    rng = np.random.default_rng(0)
    a, b, x = rng.standard_normal((3, 4)), rng.standard_normal(3), rng.standard_normal(4)
    assert Equality(a, b).residual(x) == pytest.approx(np.abs(a @ x - b).max())
    ineq = Inequality(a, a @ x - np.array([1.0, -2.0, 0.5]))  # rows 0, 2 violated by 1, 0.5
    assert ineq.violation(x) == pytest.approx(1.0)
    assert Inequality(a, a @ x + 1).violation(x) == 0.0
    assert Equality(np.zeros((0, 4)), np.zeros(0)).residual(x) == 0.0
    assert Inequality(np.zeros((0, 4)), np.zeros(0)).violation(x) == 0.0


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("facets", [3, 0, -4, 4.0, "4"])
def test_bad_facets(facets):
    with pytest.raises(InvalidParameter) as info:
        ContactWrenchConstraint(SOLE, facets=facets)
    assert info.value.name == "facets"


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf])
def test_bad_min_normal_force(value):
    with pytest.raises(InvalidParameter) as info:
        ContactWrenchConstraint(SOLE, min_normal_force=value)
    assert info.value.name == "min_normal_force"


@pytest.mark.parametrize("margin", [0.0301, 0.08, -0.001, math.nan])
def test_bad_cop_margin(margin):
    """The sole is 0.06 m wide: a margin over 0.03 m leaves no area."""
    with pytest.raises(InvalidParameter) as info:
        ContactWrenchConstraint(SOLE, cop_margin=margin)
    assert info.value.name == "cop_margin"
    ContactWrenchConstraint(SOLE, cop_margin=0.0299)  # just leaves a sliver: accepted


def _corner_decomposition_exists(contact, mu, w):
    """Whether w (at the contact frame origin, contact frame) is the sum of four corner
    forces each in the pyramid |f_x|, |f_y| ≤ μ f_z: a linear feasibility problem (HiGHS)."""
    from scipy.optimize import linprog

    (x0, x1), (y0, y1) = contact.x_range, contact.y_range
    corners = [np.array([x, y, 0.0]) for x in (x0, x1) for y in (y0, y1)]
    a_eq = np.zeros((6, 12))
    a_ub = []
    for i, p in enumerate(corners):
        a_eq[:3, 3 * i : 3 * i + 3] = np.eye(3)
        a_eq[3:, 3 * i : 3 * i + 3] = pin.skew(p)
        for j in range(2):
            for sign in (1.0, -1.0):
                row = np.zeros(12)
                row[3 * i + j], row[3 * i + 2] = sign, -mu
                a_ub.append(row)
    res = linprog(
        np.zeros(12), A_ub=np.array(a_ub), b_ub=np.zeros(len(a_ub)), A_eq=a_eq, b_eq=w,
        bounds=[(None, None)] * 12, method="highs",
    )  # fmt: skip
    return res.status == 0


@pytest.mark.parametrize("sole", ["synthetic", "icub"])
def test_corner_torsion_rows_are_the_four_corner_wrench_cone(sole, icub_sole):
    """With ``corner_torsion`` the rows are exactly the wrenches that four corner forces in
    the inscribed pyramid (μ' = μ cos(π/4)) produce, checked both ways against a linear
    decomposition problem: every sum of such corner forces meets the rows (to round-off), and
    every sampled wrench meeting them decomposes (both without the separate torsion rows).
    The separate rows alone accept wrenches that
    do not (what let an unloading foot slide): at least a fifth of the sampled ones."""
    contact = SOLE if sole == "synthetic" else icub_sole
    cons = ContactWrenchConstraint(
        contact, facets=4, min_normal_force=0.0, cop_margin=0.0, corner_torsion=True
    )
    plain = ContactWrenchConstraint(contact, facets=4, min_normal_force=0.0, cop_margin=0.0)
    assert cons.n_rows == plain.n_rows + 8 == cons.G_local.shape[0]
    mu = contact.friction * math.cos(math.pi / 4)
    (x0, x1), (y0, y1) = contact.x_range, contact.y_range
    corners = np.array([[x, y, 0.0] for x in (x0, x1) for y in (y0, y1)])
    # every row but the separate torsion ones |τ_z| ≤ μ_t f_z (a bound of its own, which
    # point forces do not imply; the corner rows carry the torsion that corners allow)
    kept = np.r_[0 : plain.n_rows - 2, plain.n_rows : cons.n_rows]
    rng = np.random.default_rng(1)
    for _ in range(300):
        fz = rng.uniform(0.0, 10.0, 4)
        forces = np.column_stack([rng.uniform(-1, 1, (4, 2)) * mu * fz[:, None], fz])
        w = np.concatenate([forces.sum(0), np.cross(corners, forces).sum(0)])
        slack = cons.G_local[kept] @ w - cons.upper[kept]
        assert slack.max() <= 1e-12 * max(1.0, np.abs(w).max())
    new_rows = slice(plain.n_rows, cons.n_rows)
    scale = np.array([3.0, 3.0, 0.0, 0.3, 1.3, 0.5])
    inside = accepted_by_plain = not_decomposable_plain = 0
    for _ in range(400):
        w = np.concatenate([[0.0, 0.0, 10.0], np.zeros(3)]) + rng.uniform(-1, 1, 6) * scale
        if (cons.G_local[kept] @ w - cons.upper[kept]).max() <= 0:
            inside += 1
            assert _corner_decomposition_exists(contact, mu, w)
        if (plain.G_local @ w - plain.upper).max() <= 0:
            accepted_by_plain += 1
            not_decomposable_plain += not _corner_decomposition_exists(contact, mu, w)
    assert inside >= 20 and cons.G_local[new_rows].shape == (8, 6)
    assert not_decomposable_plain >= accepted_by_plain // 5
