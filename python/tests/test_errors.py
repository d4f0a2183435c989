"""Bad input raises ValueError with the Rust message, never a crash."""

import numpy as np
import pytest

import dispick


@pytest.fixture
def frame(sim_frame):
    color, depth, K, background, workspace = sim_frame
    return color, depth, K


def test_wrong_color(frame):
    color, depth, K = frame
    p = dispick.Picker()
    with pytest.raises(ValueError, match=r"uint8 array of shape \(H, W, 3\).*float32"):
        p.decide(color.astype(np.float32), depth, K)
    with pytest.raises(ValueError, match=r"shape \(H, W, 3\)"):
        p.decide(color[:, :, :2], depth, K)
    with pytest.raises(ValueError, match="uint8 array"):
        p.decide(color[:, :, 0], depth, K)
    with pytest.raises(ValueError, match="uint8 array"):
        dispick.clutter_map(np.zeros((4, 4, 4, 3), np.uint8))


def test_wrong_depth(frame):
    color, depth, K = frame
    p = dispick.Picker()
    with pytest.raises(ValueError, match="float32 .* array of shape \\(H, W\\).*uint16"):
        p.decide(color, (depth * 1000).astype(np.uint16), K)
    with pytest.raises(ValueError, match="depth is 320x480 .* but color is 640x480"):
        p.decide(color, depth[:, :320], K)
    with pytest.raises(ValueError, match="float32"):
        p.decide(color, depth[None], K)
    neg = depth.copy()
    neg[10, 20] = -0.5
    with pytest.raises(ValueError, match=r"depth -0.5 at pixel \(20, 10\)"):
        p.decide(color, neg, K)
    inf = depth.copy()
    inf[0, 0] = np.inf
    with pytest.raises(ValueError, match="neither positive metres"):
        p.decide(color, inf, K)
    with pytest.raises(ValueError, match="no valid pixel"):
        p.decide(color, np.full(depth.shape, np.nan, np.float32), K)


def test_wrong_intrinsics(frame):
    color, depth, K = frame
    p = dispick.Picker()
    bad = K.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="invalid camera intrinsics"):
        p.decide(color, depth, bad)
    with pytest.raises(ValueError, match="invalid camera intrinsics"):
        p.decide(color, depth, {"fx": float("nan"), "fy": 615, "cx": 320, "cy": 240})
    with pytest.raises(ValueError, match="no `cy`"):
        p.decide(color, depth, {"fx": 615, "fy": 615, "cx": 320})
    with pytest.raises(ValueError, match="3x3"):
        p.decide(color, depth, K[:2])
    skew = K.copy()
    skew[0, 1] = 2.0
    with pytest.raises(ValueError, match="without skew"):
        p.decide(color, depth, skew)
    with pytest.raises(ValueError, match="but the image is 640x480"):
        p.decide(color, depth, {"fx": 615, "fy": 615, "cx": 320, "cy": 240, "width": 320})
    with pytest.raises(ValueError, match="3x3 matrix or a dict"):
        p.decide(color, depth, "K")


def test_implausible_frame(frame):
    color, depth, K = frame
    rng = np.random.default_rng(1)
    noise = rng.uniform(0.3, 3.0, depth.shape).astype(np.float32)
    with pytest.raises(dispick.ImplausibleFrameError, match="implausible frame"):
        dispick.Picker().decide(color, noise, K)
    assert issubclass(dispick.ImplausibleFrameError, ValueError)


def test_wrong_options(frame):
    color, depth, K = frame
    p = dispick.Picker()
    with pytest.raises(ValueError, match='unknown variant "nope" \\(one of baseline'):
        dispick.Picker("nope")
    with pytest.raises(ValueError, match="reaches beyond the 640x480 frame"):
        p.decide(color, depth, K, workspace=(0, 0, 700, 10))
    with pytest.raises(ValueError, match="four integers"):
        p.decide(color, depth, K, workspace=(0, 0, 7))
    with pytest.raises(ValueError, match='workspace "everywhere"'):
        p.decide(color, depth, K, workspace="everywhere")
    with pytest.raises(ValueError, match="finite positive distance"):
        p.decide(color, depth, K, background=-1.0)
    with pytest.raises(ValueError, match='background "table"'):
        p.decide(color, depth, K, background="table")
    with pytest.raises(ValueError, match="background depth is 10x10"):
        p.decide(color, depth, K, background=np.ones((10, 10), np.float32))
    with pytest.raises(ValueError, match="report: no grasp or push"):
        dispick.Picker().report(True)
    with pytest.raises(ValueError, match="camera_to_base"):
        p.decide(color, depth, K, hand_eye={"robot": "ur10"})
    with pytest.raises(ValueError, match="unknown arm"):
        p.decide(color, depth, K, hand_eye={"camera_to_base": np.eye(4), "robot": "ur99"})
    with pytest.raises(ValueError, match="needs the current `joints`"):
        p.decide(color, depth, K, hand_eye={"camera_to_flange": np.eye(4)})
    not_rigid = np.eye(4)
    not_rigid[0, 0] = 2.0
    with pytest.raises(ValueError, match="camera_to_base"):
        p.decide(color, depth, K, hand_eye={"camera_to_base": not_rigid})


def test_wrong_config(tmp_path):
    with pytest.raises(ValueError, match="unknown parameter `gdi.hct`"):
        dispick.Picker(config={"gdi": {"hct": 0.03}})
    with pytest.raises(ValueError, match=r"unknown table \[grasp\]"):
        dispick.Picker(config={"grasp": {}})
    with pytest.raises(ValueError, match="policy.t_global"):
        dispick.Picker(config={"policy": {"t_global": -1.0}})
    with pytest.raises(ValueError, match=r"\[policy\]"):
        dispick.Picker(config={"policy": {"top_n": "three"}})
    with pytest.raises(ValueError, match="kmodel.k_max"):
        dispick.Picker(variant="grasp-optim-adaptive", config={"kmodel": {"k_max": 0}})
    dispick.Picker(variant="grasp-optim-adaptive", config={"kmodel": {"b0": -6.0}})
    f = tmp_path / "params.toml"
    f.write_text("[gdi\nhct_m = 1")
    with pytest.raises(ValueError, match="params.toml: not TOML"):
        dispick.Picker(config=f)
    with pytest.raises(OSError):
        dispick.Picker(config=tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="config must be None, a dict or the path"):
        dispick.Picker(config=3)


def test_simulation_config():
    sim = dispick.Simulation(config={"pile": {"count_min": 2, "count_max": 2}})
    assert sim.config["pile"]["count_max"] == 2
    assert sim.new_heap(0, 0)["requested"] == 2
    kinds = dispick.Simulation.object_kinds()
    assert len(kinds) > 5
    sim = dispick.Simulation(objects=kinds[:1] * 1)
    assert sim.config["pile"]["kinds"] == kinds[:1]


def test_wrong_simulation_input():
    with pytest.raises(ValueError, match="at least one object"):
        dispick.Simulation(objects=0)
    with pytest.raises(ValueError, match="unknown table \\[scenery\\]"):
        dispick.Simulation(config={"scenery": {}})
    with pytest.raises(ValueError, match="unknown parameter `pile.count_maxx`"):
        dispick.Simulation(config={"pile": {"count_maxx": 3}})
    with pytest.raises(ValueError, match="config"):
        dispick.Simulation(config={"pile": {"count_max": "three"}})
    with pytest.raises(ValueError):
        dispick.Simulation(objects=["no_such_object"]).new_heap(0, 0)
    sim = dispick.Simulation(objects=2)
    with pytest.raises(ValueError, match="give a Decision of kind \"grasp\" or a Grasp"):
        sim.grasp({"center_px": (1, 2)})
    with pytest.raises(ValueError, match="give a Decision of kind \"push\" or a Push"):
        sim.push(None)
