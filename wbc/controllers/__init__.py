"""Controllers: momentum-based balancing, its gains, and the safety layer before the drives."""

from .com_offset_observer import ComOffsetObserver
from .disturbance_observer import DisturbanceObserver
from .gains import BalanceGains, MomentumGains, load_gains, preset_gains
from .momentum_balance_controller import (
    LAWS,
    ControllerStatus,
    MomentumBalanceController,
    momentum_balance,
)
from .safety import SafeController, SafetyLayer, SafetyStatus
from .series_elastic import SeriesElasticController

__all__ = [
    "LAWS",
    "BalanceGains",
    "ComOffsetObserver",
    "ControllerStatus",
    "DisturbanceObserver",
    "MomentumBalanceController",
    "MomentumGains",
    "SafeController",
    "SafetyLayer",
    "SafetyStatus",
    "SeriesElasticController",
    "load_gains",
    "momentum_balance",
    "preset_gains",
]
