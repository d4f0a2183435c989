"""Decide grasp, push or done on a saved camera frame.

    python realsense_frame.py path/to/scene [--seed N]

The folder holds what `dispick plan DIR` reads: color.png (or .jpg), depth.npy in metres (or a
16-bit depth.png with `depth_scale` in camera.json, 0.001 for a RealSense) and camera.json with
fx, fy, cx, cy, width, height. With a live camera, pass its arrays to `Picker.decide` directly:
colour as uint8 H x W x 3 RGB, depth as float32 metres (RealSense: z16 * depth_scale), K as
the 3x3 matrix or a dict of fx, fy, cx, cy.
"""

import argparse
import json

import dispick

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("folder")
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--variant", default="disperse-grasp", choices=dispick.variants())
args = ap.parse_args()

color, depth, K = dispick.load_frame(args.folder)
picker = dispick.Picker(args.variant, seed=args.seed)
try:
    d = picker.decide(color, depth, K, background="plane", workspace="auto")
except dispick.ImplausibleFrameError as e:
    raise SystemExit(f"{args.folder}: {e}")
print(f"{d.kind} ({d.reason}); global clutter {d.clutter['global']}")
if d.grasp is not None:
    g = d.grasp
    print(f"grasp at pixel {g.center_px}, angle {g.angle_rad:.3f} rad, opening {g.opening_m:.3f} m,")
    print(f"  camera-frame point {tuple(round(x, 4) for x in g.point_camera_m)} m, score {g.score:.1f}")
if d.push is not None:
    p = d.push
    print(f"push from {p.start_px} to {p.end_px} px ({p.length_m:.3f} m)")
print(f"decided in {d.timing_ms['total']:.1f} ms")
print(json.dumps(d.to_dict()["workspace"]["bounds_px"]), "workspace bounds (u0, v0, u1, v1)")
