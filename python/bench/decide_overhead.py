"""What `Picker.decide` costs beyond the Rust decision, at 640x480.

    python python/bench/decide_overhead.py [--repeat N] [FOLDER ...]

For each frame (simulated heaps, plus the given frame folders, e.g. ../shared/data/rgbd/*):
decides N times with a fresh picker of the same seed and reports, as medians, the wall time of
the Python call, the Rust decision's own total (`timing_ms["total"]`, measured inside
`Picker::decide_traced`) and their difference: reading the arrays into a frame, the document,
the Decision object. `to_dict()` is timed separately (it is not part of `decide`).
"""

import argparse
import statistics
import time

import numpy as np

import dispick


def frames(folders):
    sim = dispick.Simulation(objects=12)
    for i in range(3):
        sim.new_heap(0, i)
        color, depth, K = sim.observe()
        yield f"sim heap {i}", color, depth, K, sim.background(), sim.workspace()
    for f in folders:
        color, depth, K = dispick.load_frame(f)
        yield str(f).rstrip("/").split("/")[-1], color, depth, K, "plane", "auto"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("folders", nargs="*")
    a = ap.parse_args()
    print(f"{'frame':28s} {'size':>9s} {'python ms':>10s} {'rust ms':>8s} {'extra ms':>9s} {'to_dict ms':>10s}")
    extras = []
    for name, color, depth, K, bg, ws in frames(a.folders):
        dispick.Picker(seed=0).decide(color, depth, K, background=bg, workspace=ws)  # warm-up
        wall, rust, extra, todict = [], [], [], []
        for _ in range(a.repeat):
            p = dispick.Picker(seed=0)
            t0 = time.perf_counter()
            d = p.decide(color, depth, K, background=bg, workspace=ws)
            t1 = time.perf_counter()
            d.to_dict()
            t2 = time.perf_counter()
            w = (t1 - t0) * 1e3
            r = d.timing_ms["total"]
            wall.append(w)
            rust.append(r)
            extra.append(w - r)
            todict.append((t2 - t1) * 1e3)
        m = statistics.median
        extras.append(m(extra))
        size = f"{color.shape[1]}x{color.shape[0]}"
        print(f"{name:28s} {size:>9s} {m(wall):10.2f} {m(rust):8.2f} {m(extra):9.3f} {m(todict):10.3f}")
    print(f"median extra over all frames: {statistics.median(extras):.3f} ms, max {max(extras):.3f} ms")


if __name__ == "__main__":
    main()
