"""dispick.robot: UR forward and inverse kinematics."""

import numpy as np
import pytest

from dispick import robot

HOME = [np.pi, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0]


def test_models():
    assert robot.models() == ["ur3", "ur5", "ur10", "ur3e", "ur5e", "ur10e", "ur16e"]


@pytest.mark.parametrize("model", ["ur3", "ur5", "ur10", "ur3e", "ur5e", "ur10e", "ur16e"])
def test_fk_ik_round_trip(model):
    q = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.4])
    for tcp in (0.0, 0.2):
        T = robot.forward(model, q, tcp_offset_m=tcp)
        assert T.shape == (4, 4) and T.dtype == np.float64
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        sols = robot.inverse(model, T, tcp_offset_m=tcp, current=q)
        assert 1 <= len(sols) <= 8
        np.testing.assert_allclose(sols[0], q, atol=1e-9)
        for s in robot.inverse(model, T, tcp_offset_m=tcp):
            np.testing.assert_allclose(robot.forward(model, s, tcp_offset_m=tcp), T, atol=1e-9)


def test_ur10_home_pose():
    # UR10 DH: the TCP offset moves the pose 0.2 m along the flange z axis.
    a = robot.forward("ur10", HOME)
    b = robot.forward("ur10", HOME, tcp_offset_m=0.2)
    np.testing.assert_allclose(b[:3, 3] - a[:3, 3], 0.2 * a[:3, 2], atol=1e-12)
    assert a[2, 2] == pytest.approx(-1.0)  # wrist down


def test_errors():
    with pytest.raises(ValueError, match="unknown arm"):
        robot.forward("ur7", HOME)
    with pytest.raises(ValueError, match="six angles"):
        robot.forward("ur10", HOME[:5])
    with pytest.raises(ValueError, match="not a finite angle"):
        robot.forward("ur10", [np.nan] * 6)
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    with pytest.raises(ValueError):
        robot.inverse("ur10", far)
    with pytest.raises(ValueError, match="4x4"):
        robot.inverse("ur10", np.eye(3))
    with pytest.raises(ValueError, match="tcp_offset_m"):
        robot.forward("ur10", HOME, tcp_offset_m=-1.0)
