"""The package's surface: the stubs name what the module has; heavy calls release the GIL."""

import ast
import pathlib
import threading
import time

import numpy as np

import dispick
from dispick import _dispick

PKG = pathlib.Path(dispick.__file__).parent


def stub_names(path):
    tree = ast.parse(path.read_text())
    return {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}


def test_stubs_cover_the_native_module():
    public = {n for n in dir(_dispick) if not n.startswith("_") and n != "robot"}
    assert stub_names(PKG / "_dispick.pyi") >= public
    assert stub_names(PKG / "robot.pyi") == set(dispick.robot.__all__)
    assert (PKG / "py.typed").exists()
    for name in dispick.__all__:
        assert getattr(dispick, name) is not None
    assert dispick.Picker.decide.__doc__ and "GIL" in dispick.Picker.decide.__doc__


def test_decide_releases_the_gil(sim_frame):
    color, depth, K, background, workspace = sim_frame
    dispick.Picker(seed=1).decide(color, depth, K, background=background, workspace=workspace)
    span = {}
    done = threading.Event()

    def work():
        p = dispick.Picker(seed=1)
        span["t0"] = time.perf_counter()
        p.decide(color, depth, K, background=background, workspace=workspace)
        span["t1"] = time.perf_counter()
        done.set()

    t = threading.Thread(target=work)
    samples = []
    t.start()
    while not done.is_set():
        samples.append(time.perf_counter())
    t.join()
    t0, t1 = span["t0"], span["t1"]
    assert t1 - t0 > 0.01
    # Holding the GIL, the decision would keep this thread from running until it returned:
    # no sample could fall in the first half of the call.
    mid = 0.5 * (t0 + t1)
    assert any(t0 < x < mid for x in samples)


def test_decision_object(sim_frame):
    color, depth, K, background, workspace = sim_frame
    d = dispick.Picker(seed=1).decide(color, depth, K, background=background, workspace=workspace)
    doc = d.to_dict()
    assert d.kind == doc["decision"] and d.reason == doc["reason"]
    assert d.clutter == doc["clutter"] and d.candidates == doc["candidates"]
    assert set(d.timing_ms) == {"workspace", "clutter", "grasp", "push", "total", "first_call", "runs"}
    assert d.timing_ms["total"] > 0
    if d.kind == "grasp":
        g = d.grasp
        assert d.push is None
        assert g.to_dict() == doc["grasp"]
        assert list(g.center_px) == doc["grasp"]["center_px"]
        assert g.opening_m == doc["grasp"]["opening_m"] and g.score == doc["grasp"]["score"]
        assert list(g.point_camera_m) == doc["grasp"]["point_camera_m"]
        assert g.second_object_share == doc["grasp"].get("second_object_share")
        assert g.second_object_share is None or 0.0 <= g.second_object_share <= 1.0
        assert g.fits_sides == doc["grasp"].get("fits_sides")
    assert doc["frame"] == {"width": 640, "height": 480}
    assert doc["workspace"]["mode"] == "rect"
    assert doc["workspace"]["bounds_px"] == list(workspace)
    np.testing.assert_array_equal(color, sim_frame[0])  # the input is not modified
