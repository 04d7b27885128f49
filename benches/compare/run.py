#!/usr/bin/env python3
"""The engine side by side with NumPy and Numba, in one run (issue 9, perf).

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 benches/compare/run.py

1. Checks every implementation against the engine on a small irregular team (forces and
   ten steps' positions, 1e-9 relative), and stops if one disagrees.
2. Measures cycles per float64 sqrt and division with flops.c (gcc), and the clock.
3. Times one step at N = 1 024, 4 096, 16 384 followers (a lattice 0.55 m apart, every pair
   in range: d1 = 100 m): the engine through `formation.Simulation.step(k)` (GIL released,
   all cores), NumPy (one core), and the Numba variants of numba_step.py (all cores).
   Per step: the median over repetitions (at least `--reps`, 5 by default) of k steps,
   after a warm-up; each repetition starts from the same state, and k (5, or 1 at
   N = 16 384) is the same for every implementation.
4. Prints the table, writes it with the machine's numbers to `--out` (JSON) and a log-log
   plot of time per step against N (PNG, when matplotlib imports).

Sonar: left out of the NumPy and Numba steps, and off in the engine (`bearings_deg = []`)
for the compared column; the column `engine+sonar` times the engine with its default
8-bearing ring on the same empty map, so the cost of sensing is visible beside it.
`engine` runs the kernel the core picks for this CPU (`sim.kernel = "auto"`: on AVX-512,
8 lanes without sqrt or division; on AVX2, the portable arithmetic in one 256-bit register,
except on a CPU that splits 256-bit operations, AMD Zen and Zen+, where it is `portable`);
`engine-portable` the 4-lane sqrt/div one as a default x86-64 build compiles it (SSE2). The
header prints the CPU's flags and the kernel `auto` ran.

Floors: `floor` is N² pairs at one sqrt and one division each (the portable kernel's
bound), `floor½` half of it (each pair once); `floor½-fma` the AVX-512 kernel's, each
pair once at KERNEL_UOPS / 8 instructions of the FMA class a pair (counted in its inner
loop), each at flops.c's `fma_pd512` cycles.

`import formation` must be a release build (`pip install --no-build-isolation .` builds
one; `maturin develop` without `--release` does not): the script refuses a module that
carries debug info unless `--allow-debug`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402

import common  # noqa: E402
from numpy_step import NumpyStep  # noqa: E402

try:
    import numba_step  # noqa: E402
except ImportError as e:  # Numba is optional: its columns are then left out
    numba_step = None
    NUMBA_ERROR = str(e)
else:
    NUMBA_ERROR = ""

import formation  # noqa: E402
from formation.png import write_png  # noqa: E402

SIZES = (1024, 4096, 16384)


# ---------------------------------------------------------------------------------------
# The machine


def machine() -> dict:
    info: dict = {"python": platform.python_version(), "numpy": np.__version__}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in ("Model name", "CPU(s)", "Thread(s) per core", "L2 cache", "L3 cache", "Hypervisor vendor"):
                info[k.strip()] = v.strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    info["cores"] = os.cpu_count()
    info["openblas_env"] = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ}
    try:
        import threadpoolctl

        info["blas"] = [
            {k: p.get(k) for k in ("internal_api", "version", "architecture", "num_threads")}
            for p in threadpoolctl.threadpool_info()
        ]
    except ImportError:
        info["blas"] = "threadpoolctl not installed"
    if numba_step is not None:
        import numba

        info["numba"] = numba.__version__
        info["numba_threads"] = numba_step.threads()
    else:
        info["numba"] = f"not available: {NUMBA_ERROR}"
    info["formation"] = formation.__version__
    info["kernel"] = formation.AUTO_KERNEL
    flags = set()
    try:
        with open("/proc/cpuinfo") as f:
            flags = set(next((ln for ln in f if ln.startswith("flags")), "").split())
    except OSError:
        pass
    info["cpu_flags"] = {f: f in flags for f in ("avx512f", "avx2", "fma")}
    info["formation_module"] = formation._formation.__file__
    return info


def elf_sections(path: str) -> list[str]:
    """Section names of a 64-bit little-endian ELF file (the extension module)."""
    import struct

    with open(path, "rb") as f:
        data = f.read()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return []
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    headers = [struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx][4]  # sh_offset of the name table
    return [data[strtab + h[0] : data.index(b"\0", strtab + h[0])].decode() for h in headers]


def is_release(module_path: str) -> bool:
    """A release build of the extension carries no DWARF sections; a debug one does."""
    names = elf_sections(module_path)
    return bool(names) and not any(n.startswith(".debug_info") for n in names)


def flops(workdir: str) -> dict:
    """Compiles and runs flops.c: cycles per f64 sqrt/div and the clock (GHz)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise SystemExit("run.py: no C compiler (gcc) for the floor's microbenchmark")
    exe = os.path.join(workdir, "flops")
    subprocess.run([cc, "-O2", "-march=native", "-fno-math-errno", "-o", exe, os.path.join(HERE, "flops.c")], check=True)
    out = subprocess.run([exe], capture_output=True, text=True, check=True).stdout
    return {k: float(v) for k, v in (line.split() for line in out.splitlines())}


# ---------------------------------------------------------------------------------------
# Building the same state everywhere


def engine(params: common.Params, leader, followers, map_path: str, sonar: bool = False, kernel: str = "auto"):
    text = common.scenario_toml(params, leader, followers, map_path, sonar=sonar, kernel=kernel)
    sim = formation.Simulation.from_toml(text, base_dir=os.path.dirname(map_path))
    assert sim.n_followers == len(followers) and sim.leader_is_body
    return sim


def write_map(workdir: str, side_m: float, resolution: float = 0.1) -> str:
    path = os.path.join(workdir, f"empty-{side_m:g}m.png")
    if not os.path.exists(path):
        px = round(side_m / resolution)
        write_png(path, [[(255, 255, 255)] * px] * px)  # all free
    return path


def comparators(params: common.Params, n_bodies: int) -> dict:
    """name -> object with .forces(x, y) and .step(x, y, vx, vy)."""
    out = {"numpy": NumpyStep(params, n_bodies)}
    if numba_step is not None:
        for v in numba_step.NumbaStep.VARIANTS:
            out[f"numba-{v}"] = numba_step.NumbaStep(params, n_bodies, v)
    return out


# ---------------------------------------------------------------------------------------
# 1. Correctness against the engine


def check(workdir: str, n: int = 300, steps: int = 10, tol: float = 1e-9) -> list[str]:
    leader, followers, side = common.check_team(n)
    map_path = write_map(workdir, side)
    lines = []
    failed = False
    # (a) Forces: no saturation, from rest, one step gives v = u dt with u the interaction
    #     force. d1 = 4 m for the vehicle link and 15 m for the leader link cuts many pairs.
    # (b) Ten steps with f_max = 40 N and v_max = 1 m/s, which both bite.
    free = common.Params(
        f_max=0.0, v_max=0.0, vehicle=common.Link(0.3, 1.5, 4.0), leader=common.Link(0.05, 6.0, 15.0)
    )
    sat = common.Params(v_max=1.0, vehicle=common.Link(0.3, 1.5, 4.0), leader=common.Link(0.5, 6.0, 15.0))
    for label, params, k in (("forces, 1 step, no saturation", free, 1), (f"{steps} steps, saturated", sat, steps)):
        sim = engine(params, leader, followers, map_path)
        sim.step(k)
        q_ref, v_ref = sim.positions, sim.velocities
        x0, y0, _, _ = common.initial_state(leader, followers)
        q0 = np.stack([x0, y0], axis=1)
        for name, impl in comparators(params, n + 1).items():
            x, y, vx, vy = common.initial_state(leader, followers)
            for _ in range(k):
                impl.step(x, y, vx, vy)
            q, v = np.stack([x, y], axis=1), np.stack([vx, vy], axis=1)
            if k == 1:
                # The force on each robot: u = v / dt; relative to that robot's |u|.
                err = np.hypot(*(v - v_ref).T) / np.maximum(np.hypot(*v_ref.T), 1e-300)
            else:
                # Each robot's displacement, relative to its length.
                err = np.hypot(*(q - q_ref).T) / np.maximum(np.hypot(*(q_ref - q0).T), 1e-300)
            worst = float(err[1:].max())
            bits = "bit-identical" if np.array_equal(q, q_ref) and np.array_equal(v, v_ref) else f"max rel {worst:.2e}"
            ok = worst <= tol
            failed |= not ok
            lines.append(f"  {label:32s} {name:13s} {bits:20s} {'ok' if ok else 'FAIL'}")
    if failed:
        print("\n".join(lines))
        raise SystemExit(f"run.py: an implementation disagrees with the engine beyond {tol:g} relative")
    return lines


# ---------------------------------------------------------------------------------------
# 3. Timing


def steps_per_rep(n: int) -> int:
    """Steps a repetition takes: the same for every implementation at a given N, and few
    enough that the lattice never reaches a contact (the first comes at step 6 to 10),
    which would give the engine's contact bookkeeping work the others do not do."""
    return 5 if n < 16384 else 1


def timed(run_k, reset, k: int, min_reps: int, target_s: float) -> tuple[float, int, list[float]]:
    """Median seconds per step over repetitions of k steps, each from `reset()`, after a
    warm-up repetition; at least `min_reps` of them and enough to last about `target_s`."""
    reset()
    t0 = time.perf_counter()
    run_k(k)  # warm-up (JIT, caches, page faults)
    warm = time.perf_counter() - t0
    reps = min(100, max(min_reps, math.ceil(target_s / max(warm, 1e-6))))
    per_step = []
    for _ in range(reps):
        reset()
        t0 = time.perf_counter()
        run_k(k)
        per_step.append((time.perf_counter() - t0) / k)
    return statistics.median(per_step), reps, per_step


def time_engine(sim, k: int, min_reps: int, target_s: float):
    return timed(lambda k: sim.step(k), lambda: sim.reset(), k, min_reps, target_s)


def time_impl(impl, leader, followers, k: int, min_reps: int, target_s: float):
    state = {}

    def reset():
        state["s"] = common.initial_state(leader, followers)

    def run_k(k):
        x, y, vx, vy = state["s"]
        for _ in range(k):
            impl.step(x, y, vx, vy)

    return timed(run_k, reset, k, min_reps, target_s)


def floor_seconds(n: int, fl: dict, cores: int, kind: str = "pd") -> float:
    """N² (sqrt + div cycles) / (cores · clock): one sqrt and one division a pair."""
    cycles = fl[f"sqrt_{kind}"] + fl[f"div_{kind}"]
    return n * n * cycles / (cores * fl["ghz"] * 1e9)


# Instructions on the two FMA ports in one iteration (8 pairs) of the AVX-512 cubic-log
# pair-by-pair loop (objdump of sim::simd::avx512::run): 2 sub, 2 mul + 1 add (r²),
# vrsqrt14pd, 7 for the series, 3 for the weight, compare + mask + masked mul, 2 fma (the
# row's sums), 2 fnmadd (the partners'), 2 min, one register copy.
KERNEL_UOPS = 26


def fma_floor_seconds(n: int, fl: dict, cores: int) -> float:
    """N²/2 pairs · KERNEL_UOPS/8 · fma_pd512 cycles / (cores · clock); nan without AVX-512."""
    if "fma_pd512" not in fl:
        return float("nan")
    return n * n / 2 * KERNEL_UOPS / 8 * fl["fma_pd512"] / (cores * fl["ghz"] * 1e9)


def plot(results: dict, sizes, floors, fma_floors, path: str) -> str:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError as e:
        return f"no plot: matplotlib does not import ({e})"
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=110)
    for name, row in results.items():
        ns = [n for n in sizes if n in row]
        ax.loglog(ns, [row[n]["ms"] for n in ns], "o-", label=name)
    ax.loglog(list(sizes), [floors[n] * 1e3 for n in sizes], "k--", label="floor (1 sqrt + 1 div a pair, AVX2)")
    ax.loglog(list(sizes), [floors[n] * 0.5e3 for n in sizes], "k:", label="floor½ (each pair once: Newton III)")
    fma = [fma_floors.get(n, float("nan")) * 1e3 for n in sizes]
    if not any(math.isnan(v) for v in fma):
        ax.loglog(list(sizes), fma, "k-.", label="floor½-fma (AVX-512 kernel's instructions)")
    ax.set_xlabel("followers N")
    ax.set_ylabel("ms per step")
    ax.set_xticks(list(sizes), [str(n) for n in sizes])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_title("One step, every pair in range (d1 = 100 m), holonomic")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    return f"plot: {path}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--reps", type=int, default=5, help="timed repetitions at least (≥ 5 for the table)")
    ap.add_argument("--target", type=float, default=2.0, help="seconds the repetitions of one cell should last")
    ap.add_argument("--skip", nargs="*", default=[], help="implementations to leave out, e.g. numpy numba-simple")
    ap.add_argument("--out", default=os.path.join(HERE, "results.json"))
    ap.add_argument("--png", default=os.path.join(HERE, "step_vs_n.png"))
    ap.add_argument("--allow-debug", action="store_true")
    args = ap.parse_args()

    info = machine()
    if not is_release(info["formation_module"]) and not args.allow_debug:
        raise SystemExit(
            f"run.py: {info['formation_module']} carries debug info: not a release build. "
            "Build it with `pip install --no-build-isolation .` at the repository root."
        )
    load0 = os.getloadavg()
    print(f"machine: {info.get('Model name', platform.processor())}, {info['cores']} cores; load average {load0[0]:.2f}")
    print(f"formation {info['formation']} ({info['formation_module']}), numpy {info['numpy']}, numba {info['numba']}")
    has = ", ".join(f"{f} {'yes' if v else 'no'}" for f, v in info["cpu_flags"].items())
    print(f"CPU flags: {has}; `engine` runs sim.kernel = auto = {info['kernel']} (this CPU runs {', '.join(formation.PAIR_KERNELS)})")
    if info["openblas_env"]:
        print(f"note: {info['openblas_env']} set; unset both for this command to benchmark NumPy fairly")
    print(f"BLAS: {info['blas']}")

    with tempfile.TemporaryDirectory(prefix="formation-compare-") as work:
        print("\ncheck against the engine (N = 300, cutoffs in play):")
        lines = check(work)
        print("\n".join(lines))

        fl = flops(work)
        cores = info["cores"] or 1
        print(
            f"\nfloor microbenchmark: clock {fl['ghz']:.2f} GHz; cycles per f64: "
            f"sqrt {fl['sqrt_pd']:.2f} / div {fl['div_pd']:.2f} (AVX2 vsqrtpd/vdivpd, per lane), "
            f"sqrt {fl['sqrt_sd']:.2f} / div {fl['div_sd']:.2f} (scalar)"
            + (f"; 512-bit FMA {fl['fma_pd512']:.3f} (throughput)" if "fma_pd512" in fl else "")
        )
        params = common.Params()
        names = ["engine", "engine-portable", "engine+sonar", "numpy"]
        if numba_step is not None:
            names += [f"numba-{v}" for v in numba_step.NumbaStep.VARIANTS]
        names = [n for n in names if n not in args.skip]
        results: dict = {name: {} for name in names}
        floors, fma_floors = {}, {}
        for n in args.sizes:
            leader, followers, side = common.bench_team(n)
            map_path = write_map(work, side)
            floors[n] = floor_seconds(n, fl, cores)
            fma_floors[n] = fma_floor_seconds(n, fl, cores)
            k = steps_per_rep(n)
            for name in names:
                if name.startswith("engine"):
                    kernel = "portable" if name == "engine-portable" else "auto"
                    sim = engine(params, leader, followers, map_path, sonar=name == "engine+sonar", kernel=kernel)
                    med, reps, all_ = time_engine(sim, k, args.reps, args.target)
                    del sim
                else:
                    impl = comparators(params, n + 1)[name]
                    med, reps, all_ = time_impl(impl, leader, followers, k, args.reps, args.target)
                results[name][n] = {"ms": med * 1e3, "steps_per_rep": k, "reps_ms": [t * 1e3 for t in all_]}
                q1, q3 = np.percentile(all_, [25, 75])
                print(
                    f"  N = {n:6d}  {name:13s} {med * 1e3:10.2f} ms/step  "
                    f"({reps} reps of {k} steps, interquartile {(q3 - q1) / med:.0%})",
                    flush=True,
                )
    load1 = os.getloadavg()

    # The table.
    cols = [c for c in names if c != "engine"]
    head = f"{'N':>6} | {'engine':>9} | " + " | ".join(f"{c:>12}" for c in cols)
    head += " | " + " | ".join(f"{'eng/' + c:>14}" for c in cols if c != "engine+sonar")
    head += f" | {'floor':>8} | {'floor½-fma':>10} | {'floor½/port':>11} | {'fma/eng':>8}"
    print("\nms per step (median); ratios are engine time / other time (< 1: the engine is faster)")
    print(head)
    print("-" * len(head))
    for n in args.sizes:
        e = results["engine"][n]["ms"] if "engine" in results else float("nan")
        row = f"{n:>6} | {e:>9.2f} | " + " | ".join(f"{results[c][n]['ms']:>12.2f}" for c in cols)
        row += " | " + " | ".join(f"{e / results[c][n]['ms']:>14.2f}" for c in cols if c != "engine+sonar")
        p = results["engine-portable"][n]["ms"] if "engine-portable" in results else float("nan")
        row += f" | {floors[n] * 1e3:>8.2f} | {fma_floors[n] * 1e3:>10.2f} | {floors[n] * 0.5e3 / p:>11.1%}"
        row += f" | {fma_floors[n] * 1e3 / e:>8.1%}"
        print(row)
    print("\ncycles per pair and core used (t · cores · GHz / N²; NumPy uses one core, the rest all):")
    print(f"{'N':>6} | " + " | ".join(f"{c:>12}" for c in names) + f" | {'floor':>8}")
    for n in args.sizes:
        per = [results[c][n]["ms"] * 1e-3 * (1 if c == "numpy" else cores) * fl["ghz"] * 1e9 / n**2 for c in names]
        print(f"{n:>6} | " + " | ".join(f"{v:>12.1f}" for v in per) + f" | {fl['sqrt_pd'] + fl['div_pd']:>8.1f}")
    print(
        f"\nfloor = N² · (sqrt + div) / (cores · GHz) = N² · ({fl['sqrt_pd']:.2f} + {fl['div_pd']:.2f}) cycles "
        f"/ ({cores} · {fl['ghz']:.2f} GHz) = N² · {(fl['sqrt_pd'] + fl['div_pd']) / (cores * fl['ghz']):.3f} ns; "
        f"floor½ is a symmetric pass's (Newton's third law: N²/2 pairs, one sqrt and one division each), "
        f"which the engine runs for a flat team, and floor½/port the portable kernel's achieved fraction of it; "
        f"floor½-fma = N²/2 · {KERNEL_UOPS}/8 instructions · fma_pd512 cycles / (cores · GHz), the AVX-512 "
        f"kernel's bound, and fma/eng the engine's achieved fraction of that"
    )
    print(f"load average: {load0[0]:.2f} before, {load1[0]:.2f} after")
    print(plot(results, args.sizes, floors, fma_floors, args.png))
    with open(args.out, "w") as f:
        json.dump(
            {"machine": info, "flops": fl, "floor_ms": {n: floors[n] * 1e3 for n in floors},
             "floor_half_fma_ms": {n: fma_floors[n] * 1e3 for n in fma_floors}, "results": results,
             "load_before": load0, "load_after": load1, "reps": args.reps, "check": lines},
            f, indent=1, default=str,
        )
    print(f"results: {args.out}")


if __name__ == "__main__":
    main()
