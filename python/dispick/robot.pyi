"""Forward and inverse kinematics of the Universal Robots arms."""

from typing import List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

Joints = Tuple[float, float, float, float, float, float]

def models() -> List[str]:
    """``ur3``, ``ur5``, ``ur10``, ``ur3e``, ``ur5e``, ``ur10e``, ``ur16e``."""

def forward(
    model: str, joints: Sequence[float], tcp_offset_m: float = 0.0
) -> npt.NDArray[np.float64]:
    """The 4x4 TCP pose in the base frame (metres) for six joint angles (radians)."""

def inverse(
    model: str,
    pose: npt.ArrayLike,
    tcp_offset_m: float = 0.0,
    current: Optional[Sequence[float]] = None,
) -> List[Joints]:
    """Every IK solution of a 4x4 TCP pose; closest to ``current`` first when given."""
