"""Modal analysis of the elastic joints: natural frequencies and mode shapes.

Linearized about rest, with gravity off and every non-elastic coordinate held fixed (the
actuated joints clamped at ``robot.q0``, a floating base too), the free vibration of the
elastic coordinates q_e obeys

    M_ee(q0) q̈_e + D q̇_e + K (q_e − q_rest) = 0,    K = diag(k), D = diag(d),

whose undamped modes solve the generalized eigenproblem K φ = ω² M_ee φ. It is solved with
numpy alone: M_ee = L Lᵀ (Cholesky), then the symmetric eigenproblem of L⁻¹ K L⁻ᵀ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, InvalidState
from ..model.robot import Robot


@dataclass(frozen=True)
class Modes:
    """Undamped modes of the elastic joints, lowest first.

    Attributes:
        frequencies: Natural frequencies f_i = ω_i/(2π), shape (n,) [Hz].
        shapes: Mode shapes φ_i as columns over ``joints``, mass-normalized
            (φᵀ M_ee φ = I), shape (n_e, n) [rad].
        damping_ratios: Modal damping ratios ζ_i = φ_iᵀ D φ_i / (2 ω_i), shape (n,) [-]
            (exact when D is proportional to K, as with Rayleigh β damping).
        joints: Names of the elastic joints, in the order of the rows of ``shapes``.
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    damping_ratios: np.ndarray
    joints: tuple[str, ...]


def modal_analysis(robot: Robot, n: int | None = None, q: ArrayLike | None = None) -> Modes:
    """Natural frequencies, mode shapes and modal damping of the elastic joints.

    Args:
        robot: A robot with elastic joints.
        n: Number of modes, 1 <= n <= number of elastic joints; all when None.
        q: Linearization configuration, shape (nq,); default ``robot.q0`` with the elastic
            joints at rest.

    Returns:
        The ``n`` lowest modes.

    Raises:
        InvalidParameter: The robot has no elastic joints, ``n`` is not an integer in range,
            or M_ee is not positive definite.
        InvalidState: ``q`` has the wrong size or is not finite.
    """
    n_e = len(robot.elastic_joints)
    if n_e == 0:
        raise InvalidParameter(
            "robot",
            robot.name,
            "has no elastic joints: add some with wbc.elastic (SeriesElastic, FlexibleLink) "
            "or build one with wbc.elastic.cantilever",
        )
    if n is None:
        n = n_e
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= n_e:
        raise InvalidParameter("n", n, f"must be an integer in [1, {n_e}]")
    if q is None:
        q_lin = robot.q0.copy()
        q_lin[robot.elastic_q] = robot.rest
    else:
        q_lin, _ = robot.check_state(q)
    data = robot.model.createData()
    mass = pin.crba(robot.model, data, q_lin)
    mass = np.triu(mass) + np.triu(mass, 1).T
    m_ee = mass[np.ix_(robot.elastic_v, robot.elastic_v)]
    try:
        chol = np.linalg.cholesky(m_ee)
    except np.linalg.LinAlgError as err:
        raise InvalidState(
            "q", q_lin, "the mass matrix over the elastic joints is not positive definite"
        ) from err
    inv = np.linalg.inv(chol)
    reduced = inv @ np.diag(robot.stiffness) @ inv.T
    omega2, psi = np.linalg.eigh(0.5 * (reduced + reduced.T))
    omega2, psi = omega2[:n], psi[:, :n]
    shapes = inv.T @ psi
    omega = np.sqrt(np.clip(omega2, 0.0, None))
    modal_damping = np.einsum("ij,i,ij->j", shapes, robot.damping, shapes)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, modal_damping / (2.0 * omega), np.inf)
    return Modes(
        frequencies=omega / (2.0 * math.pi),
        shapes=shapes,
        damping_ratios=zeta,
        joints=tuple(e.name for e in robot.elastic_joints),
    )


def natural_frequencies(robot: Robot, n: int = 3) -> np.ndarray:
    """The ``n`` lowest natural frequencies of the elastic joints [Hz], shape (n,).

    Linearized about rest with gravity off and the other coordinates held fixed (see the
    module docstring): K φ = ω² M_ee φ, f = ω/(2π).

    Args:
        robot: A robot with elastic joints.
        n: How many, 1 <= n <= number of elastic joints.

    Raises:
        InvalidParameter: No elastic joints, or bad ``n``.
    """
    return modal_analysis(robot, n).frequencies
