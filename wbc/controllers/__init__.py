"""Controllers: momentum-based balancing and its gains."""

from .gains import BalanceGains, MomentumGains, load_gains, preset_gains
from .momentum_balance_controller import (
    LAWS,
    ControllerStatus,
    MomentumBalanceController,
    momentum_balance,
)

__all__ = [
    "LAWS",
    "BalanceGains",
    "ControllerStatus",
    "MomentumBalanceController",
    "MomentumGains",
    "load_gains",
    "momentum_balance",
    "preset_gains",
]
