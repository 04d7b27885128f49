#!/usr/bin/env python3
"""Regenerates docs/thesis/: every figure of the chapter 5 gallery and its numbers.

Runs the shipped scenarios of worlds/thesis/ through the CLI (built by
scripts/thesis_figures.sh), writes one PNG a figure into docs/thesis/, the Test 4
separation plot with matplotlib, and docs/thesis/numbers.md: the metrics of every run, the
table docs/thesis/README.md quotes. Usage: bash scripts/thesis_figures.sh
"""
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "docs", "thesis")
CLI = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "formation-cli")
WIDTH = "640"

# Test 1's remark on V_I1: the leader driven at 3 m/s straight at a follower (the first of a
# ring of four at 3 m, three more at 5 m).
_RING = [(15 + r * math.cos(2 * math.pi * k / n + ph), 15 + r * math.sin(2 * math.pi * k / n + ph))
         for r, n, ph in ((3.0, 4, 0.3), (5.0, 3, 1.0)) for k in range(n)]
PUSH = ["--set", "team.leader=[15.0, 15.0]", "--set",
        "team.followers=[" + ", ".join(f"[{x:.3f}, {y:.3f}]" for x, y in _RING) + "]",
        "--set", "leader.path=[[24.55, 17.95]]", "--set", "leader.speed=3.0"]

# (figure file, scenario, extra CLI arguments, what the row is)
RUNS = [
    ("fig5_1_quadratic", "test01_quadratic", [], "Test 1, V_I1"),
    ("fig5_1_conic", "test01_conic", [], "Test 1, V_I2"),
    ("fig5_1_cubic_log", "test01_cubic_log", [], "Test 1, V_I3"),
    ("fig5_1_push_quadratic", "test01_quadratic", PUSH, "Test 1, V_I1, leader driven at a follower"),
    ("fig5_1_push_cubic_log", "test01_cubic_log", PUSH, "Test 1, V_I3, leader driven at a follower"),
    ("fig5_3", "test02", [], "Test 2"),
    ("fig5_4a", "test03", ["--set", "leader.path=[]"], "Test 3, static leader"),
    ("fig5_4b", "test03", [], "Test 3, moving leader"),
    ("fig5_5", "test04", ["--steps", "60000"], "Test 4, 600 s"),
    ("fig5_6", "test05", [], "Test 5"),
    ("fig5_7", "test06", [], "Test 6"),
    ("fig5_7_repulsive", "test06", ["--set", "links.unlinked=repulsive"], "Test 6, unlinked repulsive"),
    ("fig5_8", "test07a", [], "Test 7a"),
    ("fig5_9", "test07b", [], "Test 7b"),
    ("fig5_10", "test08_single", [], "Test 8, one follower"),
    ("fig5_11", "test08", [], "Test 8"),
    ("fig5_11_split", "test08_split", [], "Test 8, split"),
    ("fig5_11d", "test08_held", [], "Test 8, held back"),
    ("fig5_12_off", "test08_trap", [], "trap, off"),
    ("fig5_12_v2", "test08_trap", ["--set", "tracking.mode=v2"], "trap, v2"),
    ("fig5_13", "test09_10", [], "Test 9, Table 4.10"),
    ("fig5_14", "test09_1", [], "Test 9, one follower"),
    ("fig5_15_kappa", "test09_10", ["--set", "sim.kappa=5"], "Test 9, kappa 5"),
    ("fig5_15_tuned", "test09_10_tuned", [], "Test 9, Table 5.1"),
    ("fig5_15_damped", "test09_10_damped", [], "Test 9, lateral damping"),
    ("fig5_16", "test10", [], "Test 10, v1"),
    ("fig5_16_off", "test10", ["--set", "tracking.mode=off"], "Test 10, off"),
    ("fig5_17", "test10_fooled", [], "v1 fooled"),
    ("fig5_18", "test10_fooled", ["--set", "tracking.mode=v2"], "v1 fooled world, v2"),
    ("fig5_18_test11", "test11", [], "Test 11"),
    ("cycle_v2", "test11_cycle", [], "v2 cycle"),
    ("cycle_los", "test11_cycle", ["--set", "tracking.mode=los"], "v2 cycle world, los"),
    ("fig5_20", "test12", [], "Test 12"),
]
# Figure 5.19: Test 11's formation going round the obstacle, at these steps.
SNAPSHOTS = [1040, 2170, 2260, 3225]
COLUMNS = ["arrived", "trapped", "collisions", "min_pair_distance_m", "min_obstacle_clearance_m",
           "max_speed_mps", "formation_error_m", "oscillation_index", "tracking_time_s", "cap_switches",
           "broken_links_max", "min_intergroup_distance_m"]


def run(scenario, args, png=None):
    """Runs one scenario; returns its metrics."""
    with tempfile.TemporaryDirectory() as tmp:
        metrics = os.path.join(tmp, "m.json")
        cmd = [CLI, "run", os.path.join(ROOT, "worlds", "thesis", scenario + ".toml"), "--metrics", metrics] + args
        if png:
            cmd += ["--png", png, "--png-width", WIDTH]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(metrics) as f:
            return json.load(f)


def cell(v):
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"
    return str(v)


def test04_separation():
    """Figure 5.5's sensitivity: two runs whose starts differ by 1 nm, κ = 0 and κ = 2."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def trajectory(dx, kappa):
        with tempfile.TemporaryDirectory() as tmp:
            csv = os.path.join(tmp, "t.csv")
            followers = f"team.followers=[[{19.0 + dx!r}, 15.0], [15.0, 21.0]]"
            subprocess.run([CLI, "run", os.path.join(ROOT, "worlds", "thesis", "test04.toml"), "--steps", "60000",
                            "--set", "team.leader=[15.0, 15.0]", "--set", followers, "--set", f"sim.kappa={kappa}",
                            "--trajectory", csv, "--record-every", "100"], check=True, stdout=subprocess.DEVNULL)
            rows = {}
            with open(csv) as f:
                next(f)
                for line in f:
                    t, robot, x, y = line.split(",")[:4]
                    rows.setdefault(float(t), {})[int(robot)] = (float(x), float(y))
            return rows

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=100)
    finals = {}
    for kappa, colour in (("0.0", "#D55E00"), ("2.0", "#0072B2")):
        a, b = trajectory(0.0, kappa), trajectory(1e-9, kappa)
        times = sorted(t for t in a if t in b)
        sep = [max(math.dist(a[t][r], b[t][r]) for r in a[t]) for t in times]
        ax.semilogy(times, [max(s, 1e-18) for s in sep], color=colour, label=f"κ = {kappa}")
        finals[kappa] = sep[-1]
    ax.set_xlabel("time (s)")
    ax.set_ylabel("largest separation (m)")
    ax.set_title("Test 4: two runs started 1 nm apart")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "fig5_5_separation.png"))
    return finals


def main():
    if not os.path.exists(CLI):
        sys.exit(f"{CLI} missing: run bash scripts/thesis_figures.sh")
    os.makedirs(OUT, exist_ok=True)
    lines = ["# Chapter 5 runs (generated by `bash scripts/thesis_figures.sh`)", "",
             "| figure | run | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---|" * len(COLUMNS)]
    for name, scenario, args, what in RUNS:
        m = run(scenario, args, os.path.join(OUT, name + ".png"))
        lines.append(f"| {name} | {what} | " + " | ".join(cell(m.get(c)) for c in COLUMNS) + " |")
        print(f"{name}: {what}", flush=True)
    for step in SNAPSHOTS:
        run("test11", ["--steps", str(step)], os.path.join(OUT, f"fig5_19_{step}.png"))
    # Table 5.1 decomposed: which adjustment moves the oscillation.
    lines += ["", "Test 9 (10 followers): `oscillation_index` under each of the thesis' adjustments", "",
              "| change from Table 4.10 | oscillation_index | heading_rate_rms_radps |", "|---|---|---|"]
    for what, sets in [("none", []), ("v_max 2", ["sim.v_max=2"]), ("κ 5", ["sim.kappa=5"]),
                       ("Table 5.1 links", ["links.leader.xi=0.9", "links.vehicle.xi=0.5", "links.vehicle.d0=5"]),
                       ("v_max 2, κ 5", ["sim.v_max=2", "sim.kappa=5"]),
                       ("all (test09_10_tuned)", ["sim.v_max=2", "sim.kappa=5", "links.leader.xi=0.9",
                                                  "links.vehicle.xi=0.5", "links.vehicle.d0=5"])]:
        args = [a for s in sets for a in ("--set", s)]
        m = run("test09_10", args)
        lines.append(f"| {what} | {m['oscillation_index']:.4f} | {m['heading_rate_rms_radps']:.3f} |")
    finals = test04_separation()
    lines += ["", "Test 4: separation after 600 s of two runs started 1 nm apart: "
              + ", ".join(f"κ = {k}: {v:.3g} m" for k, v in finals.items())]
    with open(os.path.join(OUT, "numbers.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
