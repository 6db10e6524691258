"""Tasks of the balancing stack: centroidal momentum and posture."""

from .feet_fixed import com_consistent_posture_map, feet_fixed_momentum_map
from .momentum_task import MomentumTask
from .posture_task import PostureTask

__all__ = ["MomentumTask", "PostureTask", "com_consistent_posture_map", "feet_fixed_momentum_map"]
