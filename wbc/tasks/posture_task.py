"""The postural task, acting in the null space of the momentum task."""

from __future__ import annotations

import numpy as np

from ..exceptions import ChoiceError

POSTURE_LAWS = ("classical", "lemma2")


class PostureTask:
    """Postural torque τ₀ over the actuated joints, affine in the contact wrenches f.

    * ``"classical"``: τ₀ = h̄_a − J̄_aᵀ f − K_p (q_a − q_a^d) − K_d (q̇_a − q̇_a^d);
    * ``"lemma2"``: τ₀ = h̄_a − J̄_aᵀ f − K̂_p N_Λ M̄_a (q_a − q_a^d) − K̂_d N_Λ M̄_a (q̇_a − q̇_a^d)
      (+ N_Λ M̄_a q̈_a^d when a reference acceleration is given),

    with h̄, J̄, M̄ Lemma 1's block-diagonal quantities restricted to the actuated joints a
    (:meth:`wbc.model.centroidal.CentroidalState.block_diagonal`) and N_Λ the null-space
    projector of Λ = J M⁻¹ B. The result is returned as τ₀ = c + Ψ f.

    Args:
        kp: K_p (or K̂_p), shape (na, na).
        kd: K_d (or K̂_d), shape (na, na).
        law: ``"classical"`` or ``"lemma2"``.
    """

    name = "posture"

    def __init__(self, kp: np.ndarray, kd: np.ndarray, law: str) -> None:
        if law not in POSTURE_LAWS:
            raise ChoiceError("posture law", law, POSTURE_LAWS)
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.law = law
        self.error = np.zeros(self.kp.shape[0])

    @property
    def dim(self) -> int:
        """Number of actuated joints."""
        return int(self.kp.shape[0])

    def compute(
        self,
        q_error: np.ndarray,
        v_error: np.ndarray,
        h_bar: np.ndarray,
        j_bar: np.ndarray,
        m_bar: np.ndarray,
        null_projector: np.ndarray,
        acceleration_desired: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(c, Ψ) with τ₀ = c + Ψ f.

        Args:
            q_error: q_a − q_a^d, shape (na,) [rad].
            v_error: q̇_a − q̇_a^d, shape (na,) [rad/s].
            h_bar: h̄_a, shape (na,) [N·m].
            j_bar: J̄_a, shape (6 n_c, na).
            m_bar: M̄_a, shape (na, na) [kg·m²].
            null_projector: N_Λ, shape (na, na).
            acceleration_desired: q̈_a^d for the ``lemma2`` posture's feed-forward
                N_Λ M̄_a q̈_a^d, shape (na,) [rad/s²]; None for none.

        Returns:
            c of shape (na,) [N·m] and Ψ = −J̄_aᵀ of shape (na, 6 n_c).
        """
        self.error[:] = q_error
        if self.law == "classical":
            feedback = self.kp @ q_error + self.kd @ v_error
        else:
            weighted = null_projector @ m_bar
            feedback = self.kp @ (weighted @ q_error) + self.kd @ (weighted @ v_error)
            if acceleration_desired is not None:
                feedback -= weighted @ acceleration_desired
        return h_bar - feedback, -j_bar.T

    def __repr__(self) -> str:
        kp = np.diag(self.kp)
        return (
            f"PostureTask(law={self.law!r}, kp∈[{kp.min():.3g}, {kp.max():.3g}], "
            f"kd={np.diag(self.kd).mean():.3g})"
        )
