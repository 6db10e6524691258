"""Linear constraints on a contact wrench: friction pyramid, unilaterality, CoP, torsion."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidParameter
from ..model.robot import ContactSurface
from ..qp.problem import INFINITY
from .records import Inequality


@dataclass(frozen=True)
class ContactWrenchConstraint:
    """Admissible wrenches of a flat rectangular contact, as G_local w ≤ h.

    The wrench w = (f, τ) acts at the contact frame origin. In the contact frame (z along the
    sole normal) it must satisfy:

    * unilaterality: f_z ≥ f_min;
    * friction pyramid inscribed in the Coulomb cone with ``facets`` faces:
      cos θ_i f_x + sin θ_i f_y ≤ μ cos(π/facets) f_z, θ_i = 2π i/facets;
    * centre of pressure inside the sole shrunk by ``cop_margin``:
      x_min + m ≤ −τ_y/f_z ≤ x_max − m and y_min + m ≤ τ_x/f_z ≤ y_max − m;
    * torsional friction |τ_z| ≤ μ_t f_z;
    * torsion coupled with the tangential force and the CoP (``corner_torsion``): the wrench
      must be the sum of four corner forces, each in the inscribed pyramid
      |f_x|, |f_y| ≤ μ' f_z, μ' = μ cos(π/facets). With X, Y the sole's half sizes and
      moments τ^c about its centre, that is (Caron, Pham, Nakamura, ICRA 2015) the pyramid,
      the CoP rows and τ_min ≤ τ^c_z ≤ τ_max, τ_min = −μ'(X+Y) f_z + |Y f_x − μ' τ^c_x| +
      |X f_y − μ' τ^c_y| and τ_max = μ'(X+Y) f_z − |Y f_x + μ' τ^c_x| − |X f_y + μ' τ^c_y|
      (eight rows). Without them the separate rows accept wrenches that four point contacts
      cannot produce: with the CoP near an edge, the tangential force and the torsion each
      within their rows, the corners slip (a foot unloading under a CoM moved over the other
      sole slid 3 cm);
    * with ``max_normal_force`` set, a last row f_z ≤ f_max (the bound contact transitions
      ramp: the friction and CoP rows scale with f_z, so f_max = 0 forces the wrench to 0).

    Attributes:
        contact: The contact surface.
        G_local: The constraint matrix in the contact frame, shape (n_rows, 6).
        upper: The bound h, shape (n_rows,).
        facets: Number of pyramid faces (≥ 4).
        min_normal_force: f_min [N].
        cop_margin: Margin m inside the sole rectangle [m].
        corner_torsion: Add the eight rows coupling torsion, tangential force and CoP (the
            balancing controller does).
        max_normal_force: f_max [N] of the optional last row, or None for no such row.
    """

    contact: ContactSurface
    facets: int = 4
    min_normal_force: float = 10.0
    cop_margin: float = 0.005
    corner_torsion: bool = False
    max_normal_force: float | None = None
    G_local: np.ndarray = field(init=False, repr=False, compare=False)
    upper: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.facets, int) or self.facets < 4:
            raise InvalidParameter("facets", self.facets, "must be an integer >= 4")
        if not (math.isfinite(self.min_normal_force) and self.min_normal_force >= 0):
            raise InvalidParameter("min_normal_force", self.min_normal_force, "must be >= 0 [N]")
        f_max = self.max_normal_force
        if f_max is not None and not (f_max >= 0 and not math.isnan(f_max)):
            raise InvalidParameter("max_normal_force", f_max, "must be >= 0 [N] (inf: none)")
        (x0, x1), (y0, y1) = self.contact.x_range, self.contact.y_range
        m = self.cop_margin
        if not (math.isfinite(m) and m >= 0 and x0 + m < x1 - m and y0 + m < y1 - m):
            raise InvalidParameter(
                "cop_margin",
                m,
                f"must be >= 0 and leave a sole area (sole {x1 - x0:.3f} m x {y1 - y0:.3f} m)",
            )
        ineq = self.local()
        object.__setattr__(self, "G_local", ineq.G)
        object.__setattr__(self, "upper", ineq.h)

    @property
    def n_rows(self) -> int:
        """Number of inequality rows."""
        return (
            1
            + self.facets
            + 4
            + 2
            + (8 if self.corner_torsion else 0)
            + (self.max_normal_force is not None)
        )

    def local(self) -> Inequality:
        """The constraint in the contact frame: G (n_rows, 6) w_local ≤ h (n_rows,)."""
        c = self.contact
        mu, mut, m = c.friction, c.torsional_friction, self.cop_margin
        (x0, x1), (y0, y1) = c.x_range, c.y_range
        rows: list[list[float]] = [[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]]
        h = [-self.min_normal_force]
        mu_in = mu * math.cos(math.pi / self.facets)
        for i in range(self.facets):
            th = 2 * math.pi * i / self.facets
            rows.append([math.cos(th), math.sin(th), -mu_in, 0, 0, 0])
            h.append(0.0)
        rows += [
            [0, 0, x0 + m, 0, 1, 0],  # (x0 + m) f_z + τ_y ≤ 0   ⇔  cop_x ≥ x0 + m
            [0, 0, -(x1 - m), 0, -1, 0],  # −τ_y − (x1 − m) f_z ≤ 0  ⇔  cop_x ≤ x1 − m
            [0, 0, y0 + m, -1, 0, 0],  # (y0 + m) f_z − τ_x ≤ 0   ⇔  cop_y ≥ y0 + m
            [0, 0, -(y1 - m), 1, 0, 0],  # τ_x − (y1 − m) f_z ≤ 0   ⇔  cop_y ≤ y1 − m
            [0, 0, -mut, 0, 0, 1],
            [0, 0, -mut, 0, 0, -1],
        ]
        h += [0.0] * 6
        if self.corner_torsion:
            rows += self._corner_torsion_rows(mu_in)
            h += [0.0] * 8
        if self.max_normal_force is not None:
            rows.append([0, 0, 1, 0, 0, 0])
            h.append(min(self.max_normal_force, INFINITY))
        return Inequality(np.array(rows, dtype=float), np.array(h), name=f"{c.name} wrench")

    def _corner_torsion_rows(self, mu: float) -> list[list[float]]:
        """τ_min ≤ τ^c_z ≤ τ_max (class docstring) as eight rows on w at the frame origin."""
        (x0, x1), (y0, y1) = self.contact.x_range, self.contact.y_range
        half_x, half_y = 0.5 * (x1 - x0), 0.5 * (y1 - y0)
        centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0])
        # [f; τ^c] = T [f; τ]: moments about the centre, τ^c = τ − c × f
        shift = np.eye(6)
        shift[3:, :3] = -np.array(
            [
                [0.0, -centre[2], centre[1]],
                [centre[2], 0.0, -centre[0]],
                [-centre[1], centre[0], 0.0],
            ]
        )
        out = []
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                # −τ_z − μ(X+Y) f_z + s1 (Y f_x − μ τ_x) + s2 (X f_y − μ τ_y) ≤ 0
                low = [s1 * half_y, s2 * half_x, -mu * (half_x + half_y), -s1 * mu, -s2 * mu, -1.0]
                # τ_z − μ(X+Y) f_z + s1 (Y f_x + μ τ_x) + s2 (X f_y + μ τ_y) ≤ 0
                high = [s1 * half_y, s2 * half_x, -mu * (half_x + half_y), s1 * mu, s2 * mu, 1.0]
                out += [list(np.array(low) @ shift), list(np.array(high) @ shift)]
        return out

    def world_matrix(self, rotation: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """G for a wrench expressed LOCAL_WORLD_ALIGNED: G_local · blkdiag(Rᵀ, Rᵀ).

        Args:
            rotation: Contact frame orientation in the world, shape (3, 3).
            out: Optional (n_rows, 6) array to write into.
        """
        out = np.empty((self.n_rows, 6)) if out is None else out
        out[:, :3] = self.G_local[:, :3] @ rotation.T
        out[:, 3:] = self.G_local[:, 3:] @ rotation.T
        return out


def center_of_pressure(
    wrench: np.ndarray, rotation: np.ndarray, min_normal_force: float = 1e-9
) -> np.ndarray:
    """Centre of pressure of a contact wrench, in the contact frame, shape (2,) [m].

    The convention of the whole package: the CoP is the point (x, y) of the sole plane (the
    contact frame's z = 0 plane) about which the wrench has no tangential moment,
    x = −τ_y / f_z, y = τ_x / f_z, with f and τ rotated into the contact frame (LOCAL axes,
    moment about the frame origin). It lies inside the sole rectangle exactly when the
    wrench satisfies the CoP rows of :class:`ContactWrenchConstraint`. A world point is
    ``placement.act([x, y, 0])`` (the visualization draws that).

    Args:
        wrench: [f; τ] at the contact frame origin, LOCAL_WORLD_ALIGNED, shape (6,) [N, N·m].
        rotation: Contact frame orientation in the world, shape (3, 3).
        min_normal_force: Normal force f_z [N] at or below which the CoP is undefined.

    Returns:
        (x, y) in the contact frame [m]; NaN, NaN when f_z ≤ ``min_normal_force``.
    """
    f = rotation.T @ wrench[:3]
    tau = rotation.T @ wrench[3:]
    if f[2] <= min_normal_force:
        return np.full(2, np.nan)
    return np.array([-tau[1] / f[2], tau[0] / f[2]])
