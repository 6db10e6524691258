"""Typed records for linear constraints on a decision vector x."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Equality:
    """A x = b.

    Attributes:
        A: Constraint matrix, shape (m, n).
        b: Right-hand side, shape (m,).
        name: What the rows mean, for error messages.
    """

    A: np.ndarray
    b: np.ndarray
    name: str = ""

    def residual(self, x: np.ndarray) -> float:
        """Largest |A x − b| (0 for an empty constraint)."""
        return float(np.abs(self.A @ x - self.b).max(initial=0.0))


@dataclass(frozen=True)
class Inequality:
    """G x ≤ h.

    Attributes:
        G: Constraint matrix, shape (m, n).
        h: Upper bound, shape (m,).
        name: What the rows mean, for error messages.
    """

    G: np.ndarray
    h: np.ndarray
    name: str = ""

    def violation(self, x: np.ndarray) -> float:
        """Largest max(G x − h, 0) (0 for an empty constraint)."""
        return float(np.maximum(self.G @ x - self.h, 0.0).max(initial=0.0))
