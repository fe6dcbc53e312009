#!/usr/bin/env python3
"""Summarises timing.json: minimum over runs, ratios POV-Ray / raytro."""
import json, statistics as st
d = json.load(open(__import__("sys").argv[1] if len(__import__("sys").argv) > 1 else "timing.json"))
mn = lambda runs, k: min(r[k] for r in runs)
rows, rat = [], {"ref": [], "q0": [], "q7": []}
crat = {"ref": [], "q0": [], "q7": []}
wrat = {"ref": [], "q0": [], "q7": []}
print("| t | POV wall s | POV trace s | POV trace CPU s | raytro ref ms | rung 0 ms | rung 7 ms | POV/ref | POV/rung 0 | POV/rung 7 | CPU: POV/ref | POV/rung 0 | POV/rung 7 | wall/wall: POV/ref | POV/rung 0 | POV/rung 7 |")
print("|" + "---|" * 16)
for t, r in d.items():
    pw, pt, pc = mn(r["pov"], "wall"), mn(r["pov"], "trace"), mn(r["pov"], "cpu")
    ms = {k: mn(r[k], "render") for k in rat}
    cpu = {k: mn(r[k], "cpu") for k in rat}
    wall = {k: mn(r[k], "wall") for k in rat}
    for k in rat:
        rat[k].append(pt / ms[k]); crat[k].append(pc / cpu[k]); wrat[k].append(pw / wall[k])
    print("| %s | %.2f | %.2f | %.2f | %.0f | %.0f | %.0f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |" % (
        t, pw, pt, pc, ms["ref"] * 1e3, ms["q0"] * 1e3, ms["q7"] * 1e3,
        pt / ms["ref"], pt / ms["q0"], pt / ms["q7"], pc / cpu["ref"], pc / cpu["q0"], pc / cpu["q7"],
        pw / wall["ref"], pw / wall["q0"], pw / wall["q7"]))
print("| **median** | | | | | | | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |" % tuple(
    st.median(x[k]) for x in (rat, crat, wrat) for k in ("ref", "q0", "q7")))
print("\nload average (1 min) during the runs: %.2f .. %.2f" % (
    min(min(r["load"]) for r in d.values()), max(max(r["load"]) for r in d.values())))
