"""dispick: learning-free robotic picking of unknown objects from clutter.

One RGB-D frame in, one decision out: grasp (a top-down parallel-jaw pose ranked by the Grasp
Decide Index), push (toward the freest point of the workspace when every good grasp sits in
clutter, measured by a Feature Congestion clutter map), or done. No training, no GPU.

>>> import dispick
>>> picker = dispick.Picker("disperse-grasp", seed=0)
>>> sim = dispick.Simulation(objects=6)
>>> _ = sim.new_heap(seed=0, index=0)
>>> color, depth, K = sim.observe()
>>> d = picker.decide(color, depth, K, background=sim.background(), workspace=sim.workspace())
>>> d.kind in ("grasp", "push", "done")
True

Bad input raises ``ValueError`` with the message of the Rust library
(``ImplausibleFrameError``, a subclass, for frames no camera would give).
"""

from . import robot
from ._dispick import (
    Decision,
    Grasp,
    ImplausibleFrameError,
    Picker,
    Push,
    Simulation,
    __version__,
    clutter_map,
    load_frame,
    variants,
)

__all__ = [
    "Decision",
    "Grasp",
    "ImplausibleFrameError",
    "Picker",
    "Push",
    "Simulation",
    "__version__",
    "clutter_map",
    "load_frame",
    "robot",
    "variants",
]
