"""Experiments: complete closed-loop runs from plain descriptions to metrics."""

from .balance import BalanceResult, BalanceSpec, run_balance

__all__ = ["BalanceResult", "BalanceSpec", "run_balance"]
