"""lvsim benchmark suite: ``python benchmarks/run.py [--quick] [--out DIR]``.

Measures on the machine at hand (medians of repeated runs) and writes
``results.json`` and ``results.md`` (default: next to this script):

- the default 200 s case after warm-up, lvsim and the SciPy peer
  (``scipy_reference.py``: solve_ivp Radau on a plain numpy right-hand side),
  their ratio in the same run, and the steps / right-hand-side evaluations per
  case of each;
- the 11-case Table 3 sweep;
- a random sweep on all cores (cases per second) and the speed-up from 1 to 2
  worker processes;
- cold start (``lvsim run`` in a fresh process with an empty compile cache)
  and warm start (the same with the cache filled);
- peak memory (RSS of the sweep process and its workers together) of random
  sweeps of growing size, planned and streamed to Parquet parts, extrapolated
  to 100 000 cases.

Speed targets are checked here, never in the test suite; ``--quick`` runs every
part on a tiny case so that a test can check the script itself.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

TARGETS = {
    "default_case_ms": 10.0,
    "speedup_vs_scipy": 1000.0,
    "random_100k_minutes": 20.0,
    "cold_start_s": 30.0,
    "warm_start_s": 2.0,
    "sweep_100k_memory_gb": 1.0,
    "two_worker_speedup": 1.8,
}


def machine() -> dict:
    """Description of the machine the numbers come from."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import scipy

    import lvsim

    mem_gb = None
    try:
        import psutil

        mem_gb = round(psutil.virtual_memory().total / 2**30, 1)
    except ImportError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gb": mem_gb,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "lvsim": lvsim.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def bench_default_case(reps: int, scipy_reps: int, duration: float) -> dict:
    import scipy_reference

    import lvsim

    rods = (4.9, 0.0, 0.0, 4.9)
    scenario = lvsim.LateralLoadTest(duration=duration, end_window=min(10.0, duration))
    lvsim.simulate(None, scenario, rods)  # warm-up (compile or load the cache)
    times = []
    result = None
    for _ in range(reps):
        t0 = time.perf_counter()
        result = lvsim.simulate(None, scenario, rods)
        times.append(time.perf_counter() - t0)
    ours = statistics.median(times)
    peer_times = []
    peer = None
    for _ in range(scipy_reps):
        peer = scipy_reference.run_reference(rods, duration=duration, rtol=1e-6)
        peer_times.append(peer["wall_time_s"])
    theirs = statistics.median(peer_times)
    var_ours = result.variation()
    var_peer = np.array(peer["variation_pa"])
    return {
        "rods_mm": list(rods),
        "duration_s": duration,
        "lvsim_median_ms": ours * 1e3,
        "lvsim_runs": reps,
        "scipy_median_s": theirs,
        "scipy_runs": scipy_reps,
        "speedup_vs_scipy": theirs / ours,
        "lvsim_steps": result.stats["steps"],
        "lvsim_rhs_evaluations": result.stats["rhs_evaluations"],
        "lvsim_lu_factorisations": result.stats["lu_factorisations"],
        "lvsim_us_per_step": ours / result.stats["steps"] * 1e6,
        "scipy_steps": peer["n_steps"],
        "scipy_rhs_columns": peer["n_rhs_columns"],
        "variation_lvsim_pa": var_ours.tolist(),
        "variation_scipy_pa": var_peer.tolist(),
        "agreement_percent": float(
            np.max(np.abs(var_ours - var_peer)) / np.max(np.abs(var_peer)) * 100
        ),
    }


def bench_table3(reps: int) -> dict:
    from lvsim.sweep import run_sweep, table3_cases

    cases = table3_cases()
    run_sweep(cases, workers=1)  # warm-up
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        res = run_sweep(cases, workers=1)
        times.append(time.perf_counter() - t0)
    return {
        "cases": len(cases),
        "workers": 1,
        "median_s": statistics.median(times),
        "failed": int(res.n_failed),
    }


def bench_random(n_cases: int, n_scaling: int) -> dict:
    from lvsim.sweep import random_cases, run_sweep

    cores = os.cpu_count() or 1
    run_sweep(random_cases(2, seed=1), workers=1)  # compile in this process
    out = {}
    t0 = time.perf_counter()
    res = run_sweep(random_cases(n_cases, seed=7), workers=cores)
    wall = time.perf_counter() - t0
    out["all_cores"] = {
        "cases": n_cases,
        "workers": cores,
        "wall_s": wall,
        "cases_per_s": n_cases / wall,
        "failed": int(res.n_failed),
    }
    scaling = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        run_sweep(random_cases(n_scaling, seed=11), workers=workers)
        scaling[workers] = time.perf_counter() - t0
    out["scaling"] = {
        "cases": n_scaling,
        "wall_1_worker_s": scaling[1],
        "wall_2_workers_s": scaling[2],
        "speedup_1_to_2": scaling[1] / scaling[2],
    }
    rate = out["all_cores"]["cases_per_s"]
    out["extrapolated_100k_minutes"] = 100_000 / rate / 60.0
    return out


def _lvsim_command() -> list[str]:
    return [sys.executable, "-m", "lvsim.cli"]


def bench_start(tmp: Path) -> dict:
    cache = tmp / "numba-cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    cmd = _lvsim_command() + ["run", "--quiet", "--out", str(tmp / "start-out")]
    out = {}
    for label in ("cold_s", "warm_s"):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True)
        out[label] = time.perf_counter() - t0
    return out


def _peak_rss_of(cmd: list[str], env: dict) -> tuple[float, float]:
    """Run ``cmd``; return (wall [s], peak summed RSS of it and its children [bytes])."""
    import psutil

    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    peak = 0
    stop = threading.Event()

    def watch():
        nonlocal peak
        parent = psutil.Process(proc.pid)
        while not stop.is_set():
            try:
                procs = [parent] + parent.children(recursive=True)
                total = 0
                for p in procs:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                peak = max(peak, total)
            except psutil.Error:
                pass
            time.sleep(0.05)

    thread = threading.Thread(target=watch, daemon=True)
    t0 = time.perf_counter()
    thread.start()
    proc.wait()
    wall = time.perf_counter() - t0
    stop.set()
    thread.join()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed with exit code {proc.returncode}")
    return wall, float(peak)


def bench_memory(sizes: list[int], tmp: Path) -> dict:
    rows = []
    for n in sizes:
        cmd = _lvsim_command() + [
            "sweep",
            "--random",
            str(n),
            "--seed",
            "3",
            "--out",
            str(tmp / f"mem-{n}"),
        ]
        wall, peak = _peak_rss_of(cmd, dict(os.environ))
        rows.append({"cases": n, "wall_s": wall, "peak_rss_mb": peak / 2**20})
    # linear fit of peak memory in the number of cases, evaluated at 100 000
    n = np.array([r["cases"] for r in rows], dtype=float)
    m = np.array([r["peak_rss_mb"] for r in rows])
    slope, intercept = np.polyfit(n, m, 1) if len(rows) > 1 else (0.0, m[0])
    return {
        "runs": rows,
        "mb_per_1000_cases": float(slope * 1000),
        "extrapolated_100k_gb": float((intercept + slope * 100_000) / 1024),
        "note": "measured on the sizes listed and extrapolated linearly to 100 000 cases",
    }


def markdown(results: dict) -> str:
    d = results["default_case"]
    lines = [
        "# lvsim benchmarks",
        "",
        f"Machine: {results['machine']['cpu']}, {results['machine']['cores']} cores, "
        f"Python {results['machine']['python']}, numba {results['machine']['numba']}; "
        f"{results['machine']['date']}.",
        "",
        "| measure | value | target |",
        "|---|---|---|",
        f"| default case (rods 4.9,0,0,4.9, {d['duration_s']:g} s), median | "
        f"{d['lvsim_median_ms']:.1f} ms | <= {TARGETS['default_case_ms']:g} ms |",
        f"| SciPy peer (Radau, rtol 1e-6), median | {d['scipy_median_s']:.2f} s | |",
        f"| speed-up over the SciPy peer | {d['speedup_vs_scipy']:.0f} x | "
        f">= {TARGETS['speedup_vs_scipy']:g} x |",
        f"| agreement of the variation with the peer | {d['agreement_percent']:.3f} % | < 1 % |",
        f"| steps / rhs evaluations per case (lvsim) | {d['lvsim_steps']} / "
        f"{d['lvsim_rhs_evaluations']} | |",
        f"| cost per step (lvsim) | {d['lvsim_us_per_step']:.2f} us | |",
        f"| steps / rhs columns per case (SciPy) | {d['scipy_steps']} / "
        f"{d['scipy_rhs_columns']} | |",
    ]
    if "table3" in results:
        t = results["table3"]
        lines.append(
            f"| Table 3 sweep ({t['cases']} cases, 1 worker), median | {t['median_s']:.2f} s | |"
        )
    if "random" in results:
        r = results["random"]
        a, s = r["all_cores"], r["scaling"]
        lines += [
            f"| random sweep, {a['cases']} cases on {a['workers']} workers | "
            f"{a['wall_s']:.1f} s ({a['cases_per_s']:.1f} cases/s) | |",
            f"| 100 000 random cases (extrapolated from that rate) | "
            f"{r['extrapolated_100k_minutes']:.1f} min | <= "
            f"{TARGETS['random_100k_minutes']:g} min |",
            f"| speed-up 1 -> 2 workers ({s['cases']} cases) | {s['speedup_1_to_2']:.2f} x | "
            f">= {TARGETS['two_worker_speedup']:g} x |",
        ]
    if "start" in results:
        st = results["start"]
        lines += [
            f"| cold start (`lvsim run`, empty compile cache) | {st['cold_s']:.1f} s | "
            f"<= {TARGETS['cold_start_s']:g} s |",
            f"| warm start (`lvsim run`, cache filled) | {st['warm_s']:.2f} s | "
            f"<= {TARGETS['warm_start_s']:g} s |",
        ]
    if "memory" in results:
        m = results["memory"]
        sizes = ", ".join(str(r["cases"]) for r in m["runs"])
        peaks = ", ".join(f"{r['peak_rss_mb']:.0f}" for r in m["runs"])
        lines.append(f"| peak RSS of sweeps of {sizes} cases | {peaks} MB | |")
        lines.append(
            f"| 100 000-case sweep (extrapolated) | "
            f"{m['extrapolated_100k_gb']:.2f} GB | <= "
            f"{TARGETS['sweep_100k_memory_gb']:g} GB |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny cases (checks the script)")
    parser.add_argument("--out", type=Path, default=HERE, help="folder for results.json/md")
    parser.add_argument(
        "--skip", default="", help="comma list of parts to skip: table3,random,start,memory"
    )
    args = parser.parse_args(argv)
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    quick = args.quick
    results: dict = {"machine": machine(), "quick": quick}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        print("default case ...", flush=True)
        results["default_case"] = bench_default_case(
            reps=3 if quick else 21, scipy_reps=1 if quick else 3, duration=20.0 if quick else 200.0
        )
        if "table3" not in skip:
            print("table 3 sweep ...", flush=True)
            results["table3"] = bench_table3(reps=1 if quick else 5)
        if "random" not in skip:
            print("random sweeps ...", flush=True)
            results["random"] = bench_random(
                n_cases=8 if quick else 10_000, n_scaling=4 if quick else 400
            )
        if "start" not in skip:
            print("cold and warm start ...", flush=True)
            results["start"] = bench_start(tmp)
        if "memory" not in skip:
            print("memory ...", flush=True)
            results["memory"] = bench_memory([4, 8] if quick else [1000, 4000], tmp)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    table = markdown(results)
    (args.out / "results.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
