"""Clear one simulated heap of 12 objects with Disperse+Grasp, one line per action."""

import dispick

sim = dispick.Simulation(objects=12)
sim.new_heap(seed=0, index=0)
picker = dispick.Picker("disperse-grasp", seed=0)
for step in range(36):  # at most three actions per object
    if sim.objects_left() == 0:
        break
    color, depth, K = sim.observe()
    d = picker.decide(color, depth, K, background=sim.background(), workspace=sim.workspace())
    if d.kind == "done":
        print(f"{step:2d} done ({d.reason})")
        break
    out = sim.grasp(d) if d.kind == "grasp" else sim.push(d)
    picker.report(out)
    what = ", ".join(out["lifted_names"]) or out["cause"] if d.kind == "grasp" else f"moved {len(out['moved'])}"
    print(f"{step:2d} {d.kind:5s} {d.reason:22s} global clutter {d.clutter['global']:.2f}  "
          f"{'ok ' if out['success'] else 'no '} {what}  ({sim.objects_left()} left)")
print(f"{sim.objects_left()} objects left")
