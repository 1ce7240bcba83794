"""The advice study of issue 13: 20 synthetic records, advice from three kinds of input.

For 20 random rod sets within +-4.9 mm (seeded), a synthetic record (sensor
noise on, `lvsim synth` defaults) is written and `lvsim.advise` is asked three
times: from the record, from the lever readings at rest plus the corner
heights (as a workshop measures them, heights with 0.3 mm noise), and from the
known rods. Each advice is applied to the true rods and the adjusted car is
simulated at 20 kN: does it meet |e_diag| <= 0.15 deg and |warp variation|
<= 3 kPa, how far does the mean ride height move, and does every lever stay
inside the dead zone at rest (at the start and at the end of the test)?

    python examples/advice_study.py [--n 20] [--workers 2] [--samples 16]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from multiprocessing import get_context
from pathlib import Path

import numpy as np

import lvsim
from lvsim.measured import synth
from lvsim.studies.advice import AdviceSettings, advise, rests_from_records
from lvsim.studies.rod_estimate import dead_zone_mm

VEHICLE = lvsim.Vehicle.default()
E_DIAG_TARGET_DEG = 0.15
WARP_TARGET_PA = 3000.0


def _check(rods_true: np.ndarray, change: np.ndarray) -> dict:
    """Simulate the adjusted car at 20 kN (and the unadjusted one, for the ride height)."""
    lever = VEHICLE.leveling_valve.lever_length
    dz = dead_zone_mm(VEHICLE)
    scenario = lvsim.LateralLoadTest(peak_force=20e3)
    after = rods_true + change
    res = lvsim.simulate(VEHICLE, scenario, tuple(after))
    before = lvsim.simulate(VEHICLE, scenario, tuple(rods_true))
    s = res.summary()
    end_levers = np.radians(res.lever_angles_deg[-1]) * lever * 1e3
    h_after = float(np.mean(np.asarray(res.spring_heights)[-1]))
    h_before = float(np.mean(np.asarray(before.spring_heights)[-1]))
    return {
        "e_diag_after_deg": s["e_diag_deg"],
        "warp_after_pa": s["variation_warp_pa"],
        "warp_before_pa": before.summary()["variation_warp_pa"],
        "ok": abs(s["e_diag_deg"]) <= E_DIAG_TARGET_DEG
        and abs(s["variation_warp_pa"]) <= WARP_TARGET_PA,
        "mean_change_mm": float(np.mean(change)),
        "ride_height_end_change_mm": (h_after - h_before) * 1e3,
        "levers_start_inside": bool(np.all(np.abs(after) <= dz)),
        "levers_end_inside": bool(np.all(np.abs(end_levers) <= dz)),
    }


def one(args: tuple[int, np.ndarray, str, int]) -> dict:
    k, rods, folder, samples = args
    settings = AdviceSettings(n_samples=samples, seed=k)
    rec = synth.synthesize_record(
        VEHICLE, tuple(rods), 20e3, None, None, synth.SensorModel(), seed=k
    )
    path = Path(folder) / f"rec{k:02d}.csv"
    synth.write_record(rec, path, "csv")
    out = {"record": k, "rods_true_mm": [float(x) for x in rods]}
    rests, _ = rests_from_records([path], VEHICLE)
    levers = rests[0].levers_mm
    heights = np.random.default_rng(1000 + k).normal(0.0, 0.3, 4)
    heights -= 0.25 * np.array([1, -1, -1, 1]) * (np.array([1, -1, -1, 1]) @ heights)  # rigid
    for mode, kw in (
        ("records", {"records": [path]}),
        ("levers+heights", {"levers_mm": levers, "heights_mm": heights}),
        ("rods", {"rods_mm": rods}),
    ):
        t0 = time.perf_counter()
        adv = advise(VEHICLE, settings=settings, **kw)
        res = _check(rods, adv.change_mm)
        res.update(
            recommendation=adv.recommendation,
            change_mm=[float(x) for x in adv.change_mm],
            e_diag_est_deg=adv.estimate.indicator_deg("warp", 0.150)[0],
            seconds=time.perf_counter() - t0,
        )
        out[mode] = res
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    rods = np.random.default_rng(13).uniform(-4.9, 4.9, size=(a.n, 4))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        jobs = [(k, rods[k], folder, a.samples) for k in range(a.n)]
        with get_context("fork").Pool(a.workers) as pool:
            rows = pool.map(one, jobs)
    for mode in ("records", "levers+heights", "rods"):
        r = [row[mode] for row in rows]
        print(
            f"{mode:15s}: {sum(x['ok'] for x in r)}/{len(r)} meet |e_diag| <= 0.15 deg and "
            f"|warp| <= 3 kPa at 20 kN; max |e_diag| after "
            f"{max(abs(x['e_diag_after_deg']) for x in r):.3f} deg, "
            f"max |warp| after {max(abs(x['warp_after_pa']) for x in r) / 1e3:.2f} kPa "
            f"(before: max {max(abs(x['warp_before_pa']) for x in r) / 1e3:.1f} kPa); "
            f"max |mean change| {max(abs(x['mean_change_mm']) for x in r):.3f} mm, "
            f"max |end ride height change| "
            f"{max(abs(x['ride_height_end_change_mm']) for x in r):.2f} mm; "
            f"levers inside at start {sum(x['levers_start_inside'] for x in r)}/{len(r)}, "
            f"at the end {sum(x['levers_end_inside'] for x in r)}/{len(r)}; "
            f"'none' {sum(x['recommendation'] == 'none' for x in r)}; "
            f"mean {np.mean([x['seconds'] for x in r]):.1f} s per advice"
        )
    print(f"total {time.perf_counter() - t0:.0f} s")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
