"""Runs the Exudyn slider-crank reference (slidercrank.py) and writes one CSV per case to results/.

    python3 tools/reference/run_slider_crank.py                       # every speed, both damping ratios
    python3 tools/reference/run_slider_crank.py --speed 150rad/s --zeta 0.02 --elements 3 5 17 \
            --summary tools/reference/results/slidercrank-convergence.csv --no-waveforms

Speeds are "<n>rpm" or "<n>rad/s". Each CSV, results/slidercrank-<speed>-zeta<z>pct.csv: crank_deg
(every 8 deg of the steady revolution) and the rod's midspan bending (surface) and axial strain,
microstrain. results/slidercrank-cases.csv: per run the mesh, step, revolutions to steady state,
the last change, the drive error, the peaks over every step and Exudyn's wall time per revolution.
"""

import argparse
import csv
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import slidercrank  # noqa: E402

SPEEDS = ["95rpm", "150rpm", "241rpm", "300rpm", "340rpm", "373rpm", "150rad/s"]
ZETAS = [0.02, 0.005]
PRODUCTION_ELEMENTS = 9
PRODUCTION_STEP = 0.16


def omega_of(speed):
    """rad/s of "<n>rpm" or "<n>rad/s"."""
    if speed.endswith("rad/s"):
        return float(speed[: -len("rad/s")])
    if speed.endswith("rpm"):
        return float(speed[: -len("rpm")]) * 2 * math.pi / 60
    raise SystemExit(f"speed {speed!r}: expected <n>rpm or <n>rad/s")


def case_name(speed, zeta):
    return f"slidercrank-{speed.replace('/', '')}-zeta{zeta * 100:g}pct.csv"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", nargs="*", default=SPEEDS)
    ap.add_argument("--zeta", type=float, nargs="*", default=ZETAS)
    ap.add_argument("--elements", type=int, nargs="*", default=[PRODUCTION_ELEMENTS])
    ap.add_argument("--steps", type=float, nargs="*", default=[PRODUCTION_STEP], help="crank degrees per step")
    ap.add_argument("--tol", type=float, default=1e-3)
    ap.add_argument("--summary", default=os.path.join(HERE, "results", "slidercrank-cases.csv"))
    ap.add_argument("--no-waveforms", action="store_true")
    args = ap.parse_args()
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    new = not os.path.exists(args.summary)
    with open(args.summary, "a", newline="") as fsum:
        w = csv.writer(fsum)
        if new:
            w.writerow(["speed", "omega_rad_s", "zeta", "beta_s", "elements_per_link", "step_deg", "dofs", "revolutions", "steady_change",
                        "drive_error_rad", "rod_bending_max", "rod_bending_min", "rod_axial_max", "rod_axial_min",
                        "rod_bending_node_max", "rod_bending_node_min", "wall_s_per_rev"])
        for speed in args.speed:
            omega = omega_of(speed)
            for zeta in args.zeta:
                for n in args.elements:
                    for step in args.steps:
                        print(f"{speed} zeta {zeta} elements {n} step {step}", flush=True)
                        deg, cur, revs, change, wall, sc = slidercrank.steady(omega, zeta, n, step, tol=args.tol, log=lambda m: print(m, flush=True))
                        b, a = (v * 1e6 for v in cur[("rod", "mid")])
                        bn, _ = (v * 1e6 for v in cur[("rod", "node")])
                        row = [speed, f"{omega:.6f}", zeta, f"{sc.beta:.6e}", n, step, sc.dofs, revs, f"{change:.3e}", f"{sc.drive_error:.2e}",
                               f"{b.max():.3f}", f"{b.min():.3f}", f"{a.max():.3f}", f"{a.min():.3f}", f"{bn.max():.3f}", f"{bn.min():.3f}", f"{wall:.3f}"]
                        w.writerow(row)
                        fsum.flush()
                        print("  " + ", ".join(map(str, row)), flush=True)
                        if args.no_waveforms:
                            continue
                        on8 = np.flatnonzero(np.abs(deg / 8.0 - np.round(deg / 8.0)) < 1e-6)
                        order = on8[np.argsort(deg[on8])]
                        path = os.path.join(HERE, "results", case_name(speed, zeta))
                        tmp = path + ".tmp"
                        with open(tmp, "w", newline="") as f:
                            cw = csv.writer(f)
                            cw.writerow(["crank_deg", "rod_bending_ustrain", "rod_axial_ustrain"])
                            for j in order:
                                cw.writerow([f"{deg[j]:g}", f"{b[j]:.4f}", f"{a[j]:.4f}"])
                        os.replace(tmp, path)


if __name__ == "__main__":
    main()
