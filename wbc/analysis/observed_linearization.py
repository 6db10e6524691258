"""Linearization of the balancing closed loop with an observer around it (CoM offset, disturbance).

The observer's filter states join the closed loop's (rigid contacts, minimal coordinates,
finite differences, as :func:`wbc.analysis.linearize`); the estimate is frozen inside one
evaluation of the dynamics and integrated as states of its own.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..controllers.com_offset_observer import ComOffsetObserver
from ..controllers.disturbance_observer import DisturbanceObserver
from .linearization import Linearization, RigidClosedLoop

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class _ObservedLoop(RigidClosedLoop):
    """The rigid closed loop of an observer with a frozen estimate; keeps the wrenches."""

    def __init__(self, observer: ComOffsetObserver, t: float) -> None:
        super().__init__(observer, t)
        self.observer = observer
        self.estimate = np.zeros(3)
        self.shift_estimate = np.zeros(3)
        self.last_wrenches = np.zeros((len(self.contacts), 6))
        self.last_momentum_rate = np.zeros(3)

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The observer's torques with the frozen estimates, shape (na,)."""
        return self.observer.torque(self.t, q, v, self.estimate, self.shift_estimate)

    def acceleration(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """ν̇, shape (nv,); keeps the contact wrenches and the angular momentum rate."""
        a, self.last_wrenches = self.contact_dynamics(q, v, self.torque(q, v))
        pin.computeCentroidalMomentumTimeVariation(self.model, self.data, q, v, a)
        self.last_momentum_rate = self.data.dhg.angular.copy()
        return a

    def augmented_rates(self, z: np.ndarray) -> np.ndarray:
        """ż at z = (x, r̂₁, r̂, ŝ₁, ŝ) (the fast lags, then the shift's), shape (2 n_s + 12,)."""
        n = 2 * self.ns
        stage1, self.estimate = z[n : n + 3], z[n + 3 : n + 6]
        shift1, self.shift_estimate = z[n + 6 : n + 9], z[n + 9 :]
        xdot = self.rates(z[:n])
        q = self.configuration(z[: self.ns])
        r = self.observer.measured_residual(q, self.last_wrenches, self.t)
        r[1:] -= self.last_momentum_rate[:2]
        w, ws = self.observer.bandwidth, self.observer.shift_bandwidth
        return np.concatenate(
            [
                xdot,
                w * (r - stage1),
                w * (stage1 - self.estimate),
                ws * (self.estimate - shift1),
                ws * (shift1 - self.shift_estimate),
            ]
        )


def linearize_observed(
    observer: ComOffsetObserver, eps: float = 1e-6, t: float = 0.0
) -> Linearization:
    """Linearize the observer's closed loop with rigid contacts, its twelve states included.

    The state is z = (s, ṡ, r̂₁, r̂, ŝ₁, ŝ): :func:`wbc.analysis.linearize`'s minimal
    coordinates plus the filter stages, ṙ̂₁ = ω_o (r − r̂₁), ṙ̂ = ω_o (r̂₁ − r̂), and the
    shift's, ṡ̂₁ = ω_s (r̂ − ŝ₁), ṡ̂ = ω_s (ŝ₁ − ŝ); r from the contact
    wrenches of the constrained dynamics (the rigid contacts' multipliers) minus L̇ (the
    centroidal angular-momentum rate of the same accelerations). Central finite
    differences, step ``eps`` [rad, rad/s] on x and ``eps`` × 10⁴ [N, N·m] on the filter
    states (a 10⁻² N·m residual moves the reference by ~4·10⁻⁵ m, as ``eps`` the joints).

    Returns:
        The augmented :class:`wbc.analysis.Linearization` (``basis`` is the joint basis Z).
    """
    start = time.perf_counter()
    loop = _ObservedLoop(observer, t)
    return _augmented_linearization(loop, loop.augmented_rates, 12, eps, start)


def _augmented_linearization(
    loop: RigidClosedLoop,
    rates: Callable[[np.ndarray], np.ndarray],
    n_extra: int,
    eps: float,
    start: float,
) -> Linearization:
    """Central differences of ``rates`` at z = 0, z = (s, ṡ, n_extra observer states).

    Steps ``eps`` on the loop's states and ``eps`` × 10⁴ on the observer's (their units are
    N and N·m, the loop's rad and rad/s).
    """
    n = 2 * loop.ns + n_extra
    steps = np.full(n, eps)
    steps[2 * loop.ns :] = eps * 1e4
    a_mat = np.zeros((n, n))
    for i in range(n):
        dz = np.zeros(n)
        dz[i] = steps[i]
        a_mat[:, i] = (rates(dz) - rates(-dz)) / (2 * steps[i])
    eig = np.linalg.eigvals(a_mat)
    eig = eig[np.argsort(-eig.real, kind="stable")]
    return Linearization(a_mat, eig, loop.basis, time.perf_counter() - start)


class _DisturbanceLoop(RigidClosedLoop):
    """The rigid closed loop of a disturbance observer with a frozen estimate r."""

    def __init__(self, observer: DisturbanceObserver, t: float, eps: float) -> None:
        super().__init__(observer, t)
        self.observer = observer
        self.estimate = np.zeros(self.robot.nv)
        self.eps = eps

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The observer's torques with the frozen estimate, shape (na,)."""
        return self.observer.torque(self.t, q, v, self.estimate)

    def augmented_rates(self, z: np.ndarray) -> np.ndarray:
        """ż at z = (x, r), shape (2 n_s + nv,); ṙ = K_o (ṗ − Sᵀ τ − k − r).

        ṗ = M ν̇ + Ṁ ν with Ṁ ν by central differences of M along ν on the manifold
        (``pin.integrate``): independent of the observer's Cᵀ ν, so the augmented matrix
        tests the identity Ṁ = C + Cᵀ the observer relies on.
        """
        n = 2 * self.ns
        self.estimate = z[n:]
        s, ds = z[: self.ns], z[self.ns : n]
        q = self.configuration(s)
        v = self.velocity(q, ds)
        tau = self.torque(q, v)
        a, wrenches = self.contact_dynamics(q, v, tau)
        xdot = np.concatenate([ds, self.basis.T @ a[6:]])
        model, data = self.model, self.data
        h = self.eps

        def inertia(qq: np.ndarray) -> np.ndarray:
            m = pin.crba(model, data, qq)
            return np.triu(m) + np.triu(m, 1).T

        m_dot = (
            inertia(pin.integrate(model, q, h * v)) - inertia(pin.integrate(model, q, -h * v))
        ) / (2 * h)
        p_dot = inertia(q) @ a + m_dot @ v
        _, known = self.observer.generalized_terms(q, v, wrenches)
        known = known + self.robot.actuation_matrix @ tau
        rdot = self.observer.bandwidth * (p_dot - known - self.estimate)
        return np.concatenate([xdot, rdot])


def linearize_disturbance_observed(
    observer: DisturbanceObserver, eps: float = 1e-6, t: float = 0.0
) -> Linearization:
    """Linearize a :class:`DisturbanceObserver`'s closed loop with rigid contacts.

    The state is z = (s, ṡ, r): :func:`wbc.analysis.linearize`'s minimal coordinates plus
    the estimate r, shape (nv,), with ṙ = K_o (ṗ − Sᵀ τ − k − r) evaluated on the rigid
    contacts' dynamics (ν̇ and the contact wrenches of the KKT system). On the exact model
    r does not depend on the loop, so the spectrum is the law's plus −K_o (nv times).
    Central finite differences, step ``eps`` [rad, rad/s] on x and ``eps`` × 10⁴ [N, N·m]
    on r.

    Returns:
        The augmented :class:`wbc.analysis.Linearization` (``basis`` is the joint basis Z).
    """
    start = time.perf_counter()
    loop = _DisturbanceLoop(observer, t, eps)
    return _augmented_linearization(loop, loop.augmented_rates, loop.robot.nv, eps, start)
