"""numpy round trips: shapes, dtypes, C and Fortran order, non-contiguous views."""

import numpy as np
import pytest

import dispick

from conftest import shared_frames


def deterministic(doc):
    """The decision document without its timings (which differ from run to run)."""
    doc = dict(doc)
    doc.pop("timing_ms")
    doc.pop("load_ms")
    return doc


def test_observation_shapes_and_dtypes(sim_frame):
    color, depth, K, background, workspace = sim_frame
    assert color.shape == (480, 640, 3) and color.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    assert K.shape == (3, 3) and K.dtype == np.float64
    assert K[0, 0] == 615.0 and K[2, 2] == 1.0
    assert background.shape == depth.shape and background.dtype == np.float32
    assert np.isfinite(depth).mean() > 0.9
    # Objects lie above the empty table.
    assert np.nanmin(depth) < np.nanmin(background)
    u0, v0, u1, v1 = workspace
    assert 0 <= u0 < u1 <= 640 and 0 <= v0 < v1 <= 480
    assert color.flags.c_contiguous and depth.flags.c_contiguous


def test_decide_same_on_every_layout(sim_frame):
    color, depth, K, background, workspace = sim_frame

    def decide(c, d, k=K, bg=background):
        return dispick.Picker(seed=4).decide(c, d, k, background=bg, workspace=workspace)

    ref = deterministic(decide(color, depth).to_dict())
    assert ref["decision"] in ("grasp", "push")
    fortran = (np.asfortranarray(color), np.asfortranarray(depth))
    assert fortran[0].flags.f_contiguous and not fortran[0].flags.c_contiguous
    # Non-contiguous views of a larger array holding the same pixels.
    big_c = np.zeros((480, 640, 6), np.uint8)
    big_c[:, :, ::2] = color
    big_d = np.zeros((480, 1280), np.float32)
    big_d[:, ::2] = depth
    views = (big_c[:, :, ::2], big_d[:, ::2])
    assert not views[0].flags.c_contiguous and not views[1].flags.c_contiguous
    # Negative strides: flipped twice is the same image, through a reversed view.
    flipped = (color[::-1][::-1], depth[::-1][::-1])
    for c, d in (fortran, views, flipped):
        assert deterministic(decide(c, d).to_dict()) == ref
    # float64 depth, a dict K and float64 background give the same decision.
    k = {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2]}
    got = decide(color, depth.astype(np.float64), k, background.astype(np.float64))
    assert deterministic(got.to_dict()) == ref
    # 0 is missing depth, like NaN.
    zeros = np.nan_to_num(depth, nan=0.0)
    assert deterministic(decide(color, zeros).to_dict()) == ref


def test_a_real_view_changes_the_answer(sim_frame):
    """The layout test above could not pass by ignoring the array: a flipped image differs."""
    color, depth, K, background, workspace = sim_frame
    p = dispick.Picker(seed=4)
    a = p.decide(color, depth, K, background=background, workspace=workspace)
    b = dispick.Picker(seed=4).decide(
        color[:, ::-1], depth[:, ::-1], K, background=background[:, ::-1], workspace=workspace
    )
    assert a.to_dict()["candidates"] != b.to_dict()["candidates"]


def test_clutter_map_layouts():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (96, 128, 3), dtype=np.uint8)
    img[:, :64] = 128  # a flat half and a noisy half
    scalar, cmap = dispick.clutter_map(img)
    assert cmap.shape == (96, 128) and cmap.dtype == np.float32
    assert scalar == pytest.approx(float(cmap.astype(np.float64).mean()), rel=1e-5)
    assert cmap[:, 100:].mean() > cmap[:, :20].mean()
    for other in (np.asfortranarray(img), img[::-1][::-1], np.repeat(img, 2, axis=2)[:, :, ::2]):
        s2, m2 = dispick.clutter_map(other)
        assert s2 == scalar
        np.testing.assert_array_equal(m2, cmap)
    # A uniform image gives the floor value of visual-clutter 1.0.7.
    s, _ = dispick.clutter_map(np.full((64, 64, 3), 128, np.uint8))
    assert s == pytest.approx(1.2482832, abs=1e-6)


@pytest.mark.skipif(not shared_frames(), reason="../shared absent: no shared RGB-D frames")
def test_load_frame_matches_the_files():
    for folder in shared_frames():
        color, depth, K = dispick.load_frame(folder)
        assert color.dtype == np.uint8 and color.ndim == 3 and color.shape[2] == 3
        assert depth.dtype == np.float32 and depth.shape == color.shape[:2]
        assert K.shape == (3, 3)
        raw = folder / "depth.npy"
        if raw.exists():
            d = np.load(raw)
            if d.dtype.kind == "f" and not _has_unit_scale(folder):
                d = d.astype(np.float32)
                d[d == 0] = np.nan
                np.testing.assert_array_equal(d, depth)


def _has_unit_scale(folder):
    import json

    cam = json.loads((folder / "camera.json").read_text())
    return "depth_scale" in cam or cam.get("depth_units", "m") not in ("m", "metres", "meters")
