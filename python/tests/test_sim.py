"""The simulator from Python: determinism, outcomes, a heap cleared by Disperse+Grasp."""

import numpy as np

import dispick


def run_steps(seed, steps):
    sim = dispick.Simulation(objects=4)
    heap = sim.new_heap(seed, 1)
    picker = dispick.Picker("disperse-grasp", seed=seed)
    log = [heap]
    frames = []
    for _ in range(steps):
        color, depth, K = sim.observe()
        frames.append((color, depth))
        d = picker.decide(color, depth, K, background=sim.background(), workspace=sim.workspace())
        if d.kind == "grasp":
            out = sim.grasp(d)
        elif d.kind == "push":
            out = sim.push(d)
        else:
            break
        picker.report(out)
        doc = d.to_dict()
        doc.pop("timing_ms")
        log.append((doc, out))
    return log, frames, sim.objects_left()


def test_same_seed_same_frames_and_outcomes():
    a = run_steps(11, 2)
    b = run_steps(11, 2)
    assert a[0] == b[0] and a[2] == b[2]
    for (ca, da), (cb, db) in zip(a[1], b[1]):
        np.testing.assert_array_equal(ca, cb)
        np.testing.assert_array_equal(da, db)
    # Another heap index is another heap.
    sim = dispick.Simulation(objects=4)
    sim.new_heap(11, 2)
    other, _, _ = sim.observe()
    assert not np.array_equal(other, a[1][0][0])


def test_outcome_dicts():
    sim = dispick.Simulation(objects=3)
    heap = sim.new_heap(5, 0)
    assert heap["requested"] == 3 and len(heap["placed"]) == sim.objects_left()
    color, depth, K = sim.observe()
    d = dispick.Picker(seed=5).decide(
        color, depth, K, background=sim.background(), workspace=sim.workspace()
    )
    assert d.kind == "grasp"
    before = sim.objects_left()
    out = sim.grasp(d.grasp)
    for key in ("success", "cause", "lifted", "lifted_names", "multi_pick", "robot_seconds"):
        assert key in out
    assert sim.objects_left() == before - len(out["lifted"]) - len(out["lost"])
    assert out["success"] == (len(out["lifted"]) > 0)
    # A push of a grasp decision is refused.
    try:
        sim.push(d)
    except ValueError as e:
        assert "not a push" in str(e)
    else:
        raise AssertionError("push accepted a grasp decision")


def test_clear_a_heap_from_python():
    sim = dispick.Simulation(objects=4)
    sim.new_heap(2, 0)
    n0 = sim.objects_left()
    picker = dispick.Picker("disperse-grasp", seed=2)
    picked = 0
    for _ in range(3 * n0):
        if sim.objects_left() == 0:
            break
        color, depth, K = sim.observe()
        d = picker.decide(color, depth, K, background=sim.background(), workspace=sim.workspace())
        if d.kind == "done":
            break
        out = sim.grasp(d) if d.kind == "grasp" else sim.push(d)
        picker.report(out)
        picked += len(out.get("lifted", []))
    assert sim.objects_left() == 0, f"{sim.objects_left()} of {n0} objects left"
    assert picked >= 1
