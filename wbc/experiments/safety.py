"""A balancing spec's safety layer: the BalanceSpec fields that make a :class:`SafetyLayer`.

The layer (:mod:`wbc.controllers.safety`) sits between the balancing controller and the
drives when ``safety`` is true or any of its settings is non-zero; it is off by default, so
that every run without these fields is unchanged. Its events become the run's ``safety_*``
metrics (:class:`SafetyMetrics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..controllers.safety import SafetyLayer, SafetyStatus
from ..exceptions import InvalidParameter, require_integer, require_number

#: BalanceSpec field → SafetyLayer field; 0 means "the layer's default" for both reals.
SAFETY_FIELDS = {
    "torque_rate_limit": "torque_rate_limit",
    "spike_threshold": "encoder_spike",
    "max_spike_ticks": "max_spike_ticks",
}


def check_safety_fields(spec: Any) -> None:
    """Check the spec's safety fields (called by BalanceSpec).

    Raises:
        InvalidParameter: ``safety`` not a bool, a negative or non-finite rate limit or
            threshold, or ``max_spike_ticks`` not an integer >= 0.
    """
    if not isinstance(spec.safety, bool):
        raise InvalidParameter("safety", spec.safety, "must be true or false")
    for name in ("torque_rate_limit", "spike_threshold"):
        if require_number(name, getattr(spec, name)) < 0:
            raise InvalidParameter(name, getattr(spec, name), "must be >= 0 (0: default)")
    require_integer("max_spike_ticks", spec.max_spike_ticks, low=0)


def safety_layer_for(spec: Any) -> SafetyLayer | None:
    """The spec's safety layer, or None when it has none.

    On when ``safety`` is true, ``torque_rate_limit`` > 0 or ``spike_threshold`` > 0: torque
    saturation at the URDF limits, the rate limit (0: none), the spike threshold (0: the
    layer's default from the velocity limits) and ``max_spike_ticks``.
    """
    if not (spec.safety or spec.torque_rate_limit > 0 or spec.spike_threshold > 0):
        return None
    return SafetyLayer(
        torque_rate_limit=spec.torque_rate_limit if spec.torque_rate_limit > 0 else math.inf,
        encoder_spike=spec.spike_threshold if spec.spike_threshold > 0 else None,
        max_spike_ticks=spec.max_spike_ticks,
    )


@dataclass(frozen=True)
class SafetyMetrics:
    """The safety layer's events over a run (all zero without a layer).

    Attributes:
        safety_saturated_ticks: Ticks with a torque clipped at its URDF effort limit.
        safety_rate_limited_ticks: Ticks with a torque limited by the rate limit.
        safety_spikes: Encoder-spike ticks rejected.
        safety_stop_reason: Why the layer stopped the controller (``"encoder_spikes"``,
            ``"nonfinite_torque"``), or ``""``.
        safety_stopped_at_s: When [s], or None.
    """

    safety_saturated_ticks: int = 0
    safety_rate_limited_ticks: int = 0
    safety_spikes: int = 0
    safety_stop_reason: str = ""
    safety_stopped_at_s: float | None = None

    @classmethod
    def of(cls, status: SafetyStatus | None) -> SafetyMetrics:
        """The metrics of a layer whose last status is ``status`` (None: no layer/tick)."""
        if status is None:
            return cls()
        return cls(
            safety_saturated_ticks=status.torque_saturated_ticks,
            safety_rate_limited_ticks=status.rate_limited_ticks,
            safety_spikes=status.spike_ticks,
            safety_stop_reason=status.stop_reason,
            safety_stopped_at_s=status.stop_time,
        )
