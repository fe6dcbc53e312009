#!/usr/bin/env python3
"""Where a frame's instructions go, by engine module, through inlining.

The engine inlines nearly everything into one function per instruction set,
so callgrind's per-function counts say little. This reads the per-instruction
counts of a callgrind run and charges each instruction to the innermost
engine source file on its inline chain (addr2line -i) that is not a helper
(simd/, vec.rs, color.rs, fixed.rs, camera.rs), then to the fill that called
it. Build with line tables and run, for example:

    CARGO_PROFILE_RELEASE_DEBUG=line-tables-only cargo build --release --target-dir target/prof --bin raytro
    valgrind --tool=callgrind --dump-instr=yes --toggle-collect='*render_band*' \\
        --callgrind-out-file=cg.out target/prof/release/raytro render --time 20.5 \\
        --quality 7 --size 1920x1080 --threads 1 --out /tmp/x.png
    python3 docs/profile.py cg.out target/prof/release/raytro
"""
import collections
import re
import subprocess
import sys

HELPERS = ("simd/", "vec.rs", "color.rs", "fixed.rs", "camera.rs")
MODULES = [
    ("tracing (tracer/, shapes.rs)", lambda p: p.startswith("tracer/") or p == "shapes.rs"),
    ("fills (subdivision/fill.rs)", lambda p: p == "subdivision/fill.rs"),
    ("refinement (refine.rs, scratch.rs)", lambda p: p in ("subdivision/refine.rs", "subdivision/scratch.rs")),
    ("traced samples (features.rs)", lambda p: p == "features.rs"),
    ("rules (subdivision/mod.rs)", lambda p: p == "subdivision/mod.rs"),
]


def self_costs(path):
    """Instruction address -> self cost, from a callgrind file with --dump-instr=yes."""
    cost, addr, after_call = collections.Counter(), 0, False
    for line in open(path):
        if line.startswith("calls="):
            after_call = True  # the next line is the call's inclusive cost
            continue
        if not (line[0] in "+-*" or line.startswith("0x")):
            continue
        field = line.split()
        a = field[0]
        addr = int(a, 16) if a.startswith("0x") else addr + int(a[1:]) if a[0] == "+" else addr - int(a[1:]) if a[0] == "-" else addr
        if after_call:
            after_call = False
        elif len(field) >= 3:
            cost[addr] += int(field[2])
    return cost


def inline_chains(binary, addrs):
    """Address -> [(function, engine-relative file)], innermost first."""
    out = subprocess.run(["addr2line", "-i", "-f", "-C", "-a", "-e", binary],
                         input="\n".join(hex(a) for a in addrs) + "\n", capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        if re.match(r"^0x[0-9a-f]+$", out[i]):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        function, where = out[i], out[i + 1]
        rel = where.split("engine/src/")[1].split(":")[0] if "engine/src/" in where else None
        chains[cur].append((function, rel))
        i += 2
    return chains


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: profile.py CALLGRIND_OUT BINARY")
    cost = self_costs(sys.argv[1])
    chains = inline_chains(sys.argv[2], sorted(cost))
    modules, fills = collections.Counter(), collections.Counter()
    for addr, c in cost.items():
        chain = chains.get(addr, [])
        files = [rel for _, rel in chain if rel and not rel.startswith(HELPERS)]
        name = next((m for m, test in MODULES if files and test(files[0])), "other")
        modules[name] += c
        entries = [m.group(0) for f, rel in chain if rel == "subdivision/fill.rs" for m in [re.search(r"\bfill_[a-z_]+", f)] if m]
        if entries:
            fills[entries[-1]] += c
    total = sum(cost.values())
    print(f"{total / 1e6:.1f} M instructions")
    for name, c in modules.most_common():
        print(f"  {name:38s} {c / 1e6:7.1f} M {100 * c / total:5.1f} %")
    print("fills, by the fill that called them:")
    for name, c in fills.most_common():
        print(f"  {name:38s} {c / 1e6:7.1f} M {100 * c / total:5.1f} %")


if __name__ == "__main__":
    main()
