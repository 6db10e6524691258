"""Controllers: momentum-based balancing and its gains."""

from .com_offset_observer import ComOffsetObserver
from .gains import BalanceGains, MomentumGains, load_gains, preset_gains
from .momentum_balance_controller import (
    LAWS,
    ControllerStatus,
    MomentumBalanceController,
    momentum_balance,
)
from .series_elastic import SeriesElasticController

__all__ = [
    "LAWS",
    "BalanceGains",
    "ComOffsetObserver",
    "ControllerStatus",
    "MomentumBalanceController",
    "MomentumGains",
    "SeriesElasticController",
    "load_gains",
    "momentum_balance",
    "preset_gains",
]
