#!/usr/bin/env python3
"""Times POV-Ray 3.7 and raytro on the same moments at 1920x1080, 3 runs each
(interleaved, one process at a time), keeping the minimum. raytro's render
time and CPU time are stamped by the LD_PRELOAD shim pngstamp.so when the
output PNG is opened: start-up + render, without the PNG encoding (~0.2 s
at 1080p). raytro runs RAYTRO_REPS times per POV-Ray run."""
import json, os, re, subprocess, sys, time

TIMES = [20.5, 36.5, 45.5, 58.5, 77.5]
REPS = 3
W, H = 1920, 1080
RAYTRO = "./raytro"

def wall(cmd):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode:
        sys.exit("failed: %s\n%s" % (cmd, p.stderr[-2000:]))
    return dt, p

def pov(t):
    dt, p = wall(["povray", "+Iscene-%s.pov" % t, "+W%d" % W, "+H%d" % H, "-D", "-A", "+WT2",
                  "File_Gamma=sRGB", "+Opov1080-%s.png" % t])
    log = p.stdout + p.stderr
    m = re.search(r"Trace Time:.*\(([\d.]+) seconds\)\s*\n\s*using (\d+) thread\(s\) with ([\d.]+) CPU", log)
    parse = re.search(r"Parse Time:.*\(([\d.]+) seconds\)", log)
    open("pov1080-%s.log" % t, "w").write(log)
    return {"wall": dt, "trace": float(m.group(1)), "cpu": float(m.group(3)), "parse": float(parse.group(1))}

def raytro(t, extra):
    out = "ray1080-%s-%s.png" % (t, "_".join(extra) or "q0")
    cmd = [RAYTRO, "render", "--time", str(t), "--size", "%dx%d" % (W, H), "--out", out] + extra
    env = dict(os.environ, LD_PRELOAD=os.path.abspath("pngstamp.so"))
    t_spawn = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    dt = time.time() - t_spawn
    m = re.search(r"PNGSTAMP ([\d.]+) ([\d.]+)", p.stderr)
    if p.returncode or not m:
        sys.exit("failed: %s\n%s" % (cmd, p.stderr[-2000:]))
    return {"wall": dt, "render": float(m.group(1)) - t_spawn, "cpu": float(m.group(2))}

RAYTRO_REPS = 3
res = {}
for t in TIMES:
    runs = {"pov": [], "ref": [], "q7": [], "q0": []}
    for r in range(REPS):
        runs["pov"].append(pov(t))
        for _ in range(RAYTRO_REPS):
            runs["ref"].append(raytro(t, ["--reference"]))
            runs["q7"].append(raytro(t, ["--quality", "7"]))
            runs["q0"].append(raytro(t, []))
        runs.setdefault("load", []).append(float(open("/proc/loadavg").read().split()[0]))
        print(t, r, {k: v[-1] for k, v in runs.items()}, flush=True)
    res[str(t)] = runs
json.dump(res, open("timing.json", "w"), indent=1)
