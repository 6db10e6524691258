"""Lumped-mass flexible links (Khalil & Gautier; Feliu): the chain of bodies and springs.

A flexible link of length L is cut into N equal segments ``[(i−1)L/N, iL/N]``. A passive
revolute joint about each bending axis (and, optionally, the beam axis for torsion) sits at the
*midpoint* ``s_i = (i − ½) L/N`` of segment i, with stiffness ``k = N·EI/L`` (torsion:
``N·GJ/L``). The rigid bodies are the pieces of beam between consecutive joints: the first half
segment ``[0, s_1]`` stays rigidly attached to the root, body i spans ``[s_i, s_{i+1}]`` and the
last one ``[s_N, L]``; each carries exactly the mass and rotational inertia of the beam material
it spans (a slender rod: ``ρA·l`` at the centre of the span, ``ρA·l³/12`` about the transverse
axes, ``ρI_p·l`` about the beam axis), the last one the tip mass and inertia as well.

This is the midpoint rule for the beam's compliance: the static tip deflection under a tip
force F is ``F L³/(3EI) · (1 − 1/(4N²))`` and the natural frequencies converge to the
Euler–Bernoulli clamped–free ones at second order (measured: slope −2.0 over N = 4…32, first
frequency 0.36 % off at N = 8). Putting the first joint at the clamp with the same k is only
first order (≈ 10 % off at N = 8) and is not used. The rotary inertia of the cross-section is
neglected (Euler–Bernoulli), and so is the geometric stiffening by gravity.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..annotations import ElasticParams
from ..urdf import transform
from .beam import Beam

if TYPE_CHECKING:
    import yourdfpy


# ------------------------------------------------------------------------------- lumped chain
@dataclass
class _Body:
    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # body frame [m]
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about the CoM
    box: tuple[np.ndarray, np.ndarray] | None = None  # visual (size, centre) [m]

    def inertial(self) -> yourdfpy.Inertial | None:
        """The URDF inertial (None for a massless, inertia-less frame)."""
        import yourdfpy

        if self.mass <= 0.0 and not np.any(self.inertia):
            return None
        return yourdfpy.Inertial(
            origin=transform(self.com), mass=float(self.mass), inertia=np.array(self.inertia)
        )

    def link(self) -> yourdfpy.Link:
        """The URDF link, with a steel box visual when ``box`` is set."""
        import yourdfpy

        visuals = []
        if self.box is not None:
            size, centre = self.box
            steel = yourdfpy.Material(
                name="steel", color=yourdfpy.Color(rgba=np.array([0.6, 0.6, 0.65, 1.0]))
            )
            visuals.append(
                yourdfpy.Visual(
                    name=f"{self.name}_visual",
                    origin=transform(centre),
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array(size))),
                    material=steel,
                )
            )
        return yourdfpy.Link(name=self.name, inertial=self.inertial(), visuals=visuals)


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    axis: np.ndarray | None = None
    limit: tuple[float, float, float, float] | None = None  # lower, upper, effort, velocity

    def joint(self) -> yourdfpy.Joint:
        """The URDF joint."""
        import yourdfpy

        limit = None
        if self.limit is not None:
            lower, upper, effort, velocity = self.limit
            limit = yourdfpy.Limit(effort=effort, velocity=velocity, lower=lower, upper=upper)
        return yourdfpy.Joint(
            name=self.name,
            type=self.type,
            parent=self.parent,
            child=self.child,
            origin=transform(self.xyz, self.rotation),
            axis=None if self.axis is None else np.array(self.axis, dtype=float),
            limit=limit,
        )


_PASSIVE_LIMIT = (-math.pi, math.pi, 0.0, 100.0)
_Share = tuple[float, np.ndarray, np.ndarray]  # mass, CoM, inertia about the CoM


def _segment_spans(length: float, n: int) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Joint positions s_i = (i − ½)L/N and the spans of the N + 1 rigid pieces."""
    s = (np.arange(n) + 0.5) * (length / n)
    ends = [0.0, *s.tolist(), length]
    return s, [(ends[i], ends[i + 1]) for i in range(n + 1)]


def _combine(a: _Share, b: _Share) -> _Share:
    """Mass, CoM and inertia about the CoM of two rigid pieces expressed in one frame."""
    (m1, c1, i1), (m2, c2, i2) = a, b
    m = m1 + m2
    if m <= 0.0:
        return 0.0, np.zeros(3), i1 + i2
    c = (m1 * c1 + m2 * c2) / m
    total = i1 + i2
    for mi, ci in ((m1, c1), (m2, c2)):
        d = ci - c
        total = total + mi * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, c, total


def _rod_shares(
    u: np.ndarray, mass_per_length: float, polar: float
) -> Callable[[list[tuple[float, float]]], list[_Share]]:
    """Pieces of a uniform slender rod along u, in the frame of the rod's root."""
    axial = np.outer(u, u)

    def shares(spans: list[tuple[float, float]]) -> list[_Share]:
        out = []
        for a, b in spans:
            length = b - a
            m = mass_per_length * length
            inertia = polar * length * axial + m * length**2 / 12.0 * (np.eye(3) - axial)
            out.append((m, 0.5 * (a + b) * u, inertia))
        return out

    return shares


def _spread_shares(
    u: np.ndarray, length: float, mass: float, com: np.ndarray, inertia: np.ndarray
) -> Callable[[list[tuple[float, float]]], list[_Share]]:
    """A rigid link's mass spread uniformly along the line through its CoM parallel to u."""

    def shares(spans: list[tuple[float, float]]) -> list[_Share]:
        w = np.array([(b - a) / length for a, b in spans])
        offset = np.array([0.5 * (a + b) for a, b in spans]) - 0.5 * length
        variance = float(w @ offset**2)
        transverse = mass * variance * (np.eye(3) - np.outer(u, u))
        scale = 1.0
        if np.linalg.eigvalsh(inertia - transverse).min() < -1e-12 * np.trace(inertia):
            lo, hi = 0.0, 1.0  # the largest reduction that keeps the inertia PSD
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                ok = np.linalg.eigvalsh(inertia - mid * transverse).min() >= 0.0
                lo, hi = (mid, hi) if ok else (lo, mid)
            scale = lo
        reduced = inertia - scale * transverse
        return [(wi * mass, com + oi * u, wi * reduced) for wi, oi in zip(w, offset, strict=True)]

    return shares


def _lumped_chain(
    prefix: str,
    root: str,
    u: np.ndarray,
    length: float,
    segments: int,
    axes: Sequence[tuple[str, np.ndarray, float]],
    beta: float,
    shares: Callable[[list[tuple[float, float]]], list[_Share]],
    tip: _Share | None = None,
    section: tuple[float, float] | None = None,
) -> tuple[_Share, list[_Body], list[_Joint], dict[str, ElasticParams], str, float]:
    """The bodies and passive joints of a lumped flexible link hanging from ``root``.

    Every body frame is parallel to the root frame and sits at its joint, s_i·u. Joint i has one
    revolute joint per entry of ``axes`` (tag, axis in the root frame, E·I or G·J), chained
    through massless links at the same point.

    Returns:
        The root's piece, the new bodies and joints, their spring parameters, the name of the
        last body and the arc length s_N of its frame.
    """
    s, spans = _segment_spans(length, segments)
    pieces = shares(spans)
    bodies: list[_Body] = []
    joints: list[_Joint] = []
    params: dict[str, ElasticParams] = {}
    parent, parent_s = root, 0.0
    for i in range(1, segments + 1):
        body = f"{prefix}_seg{i}"
        for a, (tag, axis, modulus) in enumerate(axes):
            name = f"{prefix}_flex{i}_{tag}"
            child = body if a == len(axes) - 1 else f"{name}_link"
            xyz = (s[i - 1] - parent_s) * u if a == 0 else np.zeros(3)
            joints.append(_Joint(name, "revolute", parent, child, xyz, np.eye(3), axis))
            joints[-1].limit = _PASSIVE_LIMIT
            if child != body:
                bodies.append(_Body(child))
            k = segments * modulus / length
            params[name] = ElasticParams(stiffness=k, damping=beta * k, rest=0.0)
            parent = child
        parent_s = float(s[i - 1])
        piece = pieces[i]
        if i == segments and tip is not None:
            piece = _combine(piece, tip)
        m, com, inertia = piece
        box = None
        if section is not None:
            lo, hi = spans[i]
            box = (np.array([hi - lo, section[1], section[0]]), (0.5 * (lo + hi) - s[i - 1]) * u)
        bodies.append(_Body(body, m, com - parent_s * u, inertia, box))
    return pieces[0], bodies, joints, params, f"{prefix}_seg{segments}", parent_s


def _first_mode_rate(beam: Beam, segments: int) -> float:
    """ω₁ [rad/s] of the beam's discretized clamped-free model (straight, so axes decouple)."""
    s, spans = _segment_spans(beam.length, segments)
    rho_a = beam.mass_per_length
    polar = beam.polar_inertia_per_length or 0.0
    pieces = []  # (mass, centre, transverse inertia, axial inertia) of bodies 1..N
    for i, (a, b) in enumerate(spans[1:], start=1):
        length = b - a
        parts = [(rho_a * length, 0.5 * (a + b), rho_a * length**3 / 12.0, polar * length)]
        if i == segments:
            parts.append((beam.tip_mass, beam.length, beam.tip_inertia, beam.tip_inertia))
        pieces.append(parts)
    moduli = [(ei, False) for ei in beam.bending_stiffness]
    if beam.GJ is not None:
        moduli.append((beam.GJ, True))
    rates = []
    for modulus, torsion in moduli:
        mass_matrix = np.zeros((segments, segments))
        for j, parts in enumerate(pieces):
            for m, x, i_t, i_a in parts:
                if torsion:
                    mass_matrix[: j + 1, : j + 1] += i_a
                else:
                    r = x - s[: j + 1]
                    mass_matrix[: j + 1, : j + 1] += m * np.outer(r, r) + i_t
        chol = np.linalg.cholesky(mass_matrix)
        inv = np.linalg.inv(chol)
        k = segments * modulus / beam.length
        rates.append(math.sqrt(float(np.linalg.eigvalsh(k * inv @ inv.T).min())))
    return min(rates)


def _beam_beta(beam: Beam, segments: int) -> float:
    if beam.rayleigh_beta is not None:
        return float(beam.rayleigh_beta)
    if beam.damping_ratio is not None:
        return 2.0 * float(beam.damping_ratio) / _first_mode_rate(beam, segments)
    return 0.0


def _beam_axes(beam: Beam, axes: Sequence[np.ndarray], u: np.ndarray) -> list:
    moduli = beam.bending_stiffness
    out = [(("bend", "bend2")[i], axes[i], ei) for i, ei in enumerate(moduli)]
    if beam.GJ is not None:
        out.append(("twist", u, float(beam.GJ)))
    return out


def _tip_share(beam: Beam, u: np.ndarray) -> _Share | None:
    if beam.tip_mass == 0.0 and beam.tip_inertia == 0.0:
        return None
    return beam.tip_mass, beam.length * u, beam.tip_inertia * np.eye(3)
