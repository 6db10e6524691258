"""Quadratic programs: an inspectable problem, a solution record, the proxsuite adapter."""

from .problem import INFINITY, Problem, Solution
from .proxqp_solver import ProxQPSolver

__all__ = ["INFINITY", "Problem", "ProxQPSolver", "Solution"]
