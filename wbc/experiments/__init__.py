"""Experiments: complete closed-loop runs from plain descriptions to metrics."""

from .balance import BalanceResult, BalanceSpec, run_balance
from .yoga import YogaResult, run_yoga

__all__ = ["BalanceResult", "BalanceSpec", "YogaResult", "run_balance", "run_yoga"]
