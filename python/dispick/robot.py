"""Forward and inverse kinematics of the Universal Robots arms (UR3, UR5, UR10 and the e-series).

>>> from dispick import robot
>>> T = robot.forward("ur10", [3.1416, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], tcp_offset_m=0.2)
>>> T.shape
(4, 4)
>>> q = robot.inverse("ur10", T, tcp_offset_m=0.2, current=[3.14, -1.57, 1.57, -1.57, -1.57, 0.0])[0]
"""

from ._dispick import robot as _native

models = _native.models
forward = _native.forward
inverse = _native.inverse

__all__ = ["forward", "inverse", "models"]
