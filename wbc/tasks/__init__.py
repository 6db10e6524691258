"""Tasks of the balancing stack: centroidal momentum, posture, frames of the reference."""

from .feet_fixed import com_consistent_posture_map, feet_fixed_momentum_map
from .frame_task import FrameTask
from .momentum_task import MomentumTask
from .posture_task import PostureTask

__all__ = [
    "FrameTask",
    "MomentumTask",
    "PostureTask",
    "com_consistent_posture_map",
    "feet_fixed_momentum_map",
]
