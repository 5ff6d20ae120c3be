"""Runs the Exudyn reference cases and writes one CSV per (speed, damping ratio) to results/.

    python3 tools/reference/run_reference.py                 # all 12 cases, the production mesh
    python3 tools/reference/run_reference.py --rpm 373 --zeta 0.02 --elements 2 4 8 --steps 0.16

Each CSV: crank_deg (every 8 deg of the steady revolution, ked's report.md angles) and the
midspan bending (surface) and axial strains of the coupler and the output link, microstrain.
results/cases.csv lists, per run, the mesh, step, revolutions to steady state, the change
between the last two revolutions, the peaks over every step, and Exudyn's wall time.
"""

import argparse
import csv
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fourbar  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SPEEDS = [95, 150, 241, 300, 340, 373]
ZETAS = [0.02, 0.005]
PRODUCTION_ELEMENTS = 9
PRODUCTION_STEP = 0.16


def case_name(rpm, zeta):
    return f"fourbar-{rpm}rpm-zeta{zeta * 100:g}pct.csv"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rpm", type=float, nargs="*", default=SPEEDS)
    ap.add_argument("--zeta", type=float, nargs="*", default=ZETAS)
    ap.add_argument("--elements", type=int, nargs="*", default=[PRODUCTION_ELEMENTS])
    ap.add_argument("--steps", type=float, nargs="*", default=[PRODUCTION_STEP], help="crank degrees per step")
    ap.add_argument("--tol", type=float, default=1e-3, help="steady state: change between revolutions / peak")
    ap.add_argument("--summary", default=os.path.join(HERE, "results", "cases.csv"))
    ap.add_argument("--no-waveforms", action="store_true", help="only the summary row (convergence studies)")
    args = ap.parse_args()
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    new = not os.path.exists(args.summary)
    with open(args.summary, "a", newline="") as fsum:
        w = csv.writer(fsum)
        if new:
            w.writerow(
                ["rpm", "zeta", "beta_s", "elements_per_link", "step_deg", "dofs", "revolutions", "steady_change", "drive_error_rad",
                 "coupler_bending_max", "coupler_bending_min", "output_bending_max", "output_bending_min",
                 "coupler_axial_max", "coupler_axial_min", "output_axial_max", "output_axial_min",
                 "coupler_bending_node_max", "coupler_bending_node_min", "output_bending_node_max", "output_bending_node_min", "wall_s_per_rev"]
            )
        for rpm in args.rpm:
            rpm = int(rpm) if float(rpm).is_integer() else rpm
            for zeta in args.zeta:
                for n in args.elements:
                    for step in args.steps:
                        print(f"rpm {rpm} zeta {zeta} elements {n} step {step}", flush=True)
                        deg, cur, revs, change, wall, fb = fourbar.steady(rpm, zeta, n, step, tol=args.tol, log=lambda m: print(m, flush=True))
                        u = {k: (b * 1e6, a * 1e6) for (k, est), (b, a) in cur.items() if est == "mid"}
                        node = {k: (b * 1e6, a * 1e6) for (k, est), (b, a) in cur.items() if est == "node"}
                        row = [rpm, zeta, f"{fb.beta:.6e}", n, step, fb.dofs, revs, f"{change:.3e}", f"{fb.drive_error:.2e}"]
                        for k in ("coupler", "output"):
                            row += [f"{u[k][0].max():.3f}", f"{u[k][0].min():.3f}"]
                        for k in ("coupler", "output"):
                            row += [f"{u[k][1].max():.3f}", f"{u[k][1].min():.3f}"]
                        for k in ("coupler", "output"):
                            row += [f"{node[k][0].max():.3f}", f"{node[k][0].min():.3f}"]
                        row.append(f"{wall:.3f}")
                        w.writerow(row)
                        fsum.flush()
                        print("  " + ", ".join(map(str, row)), flush=True)
                        if args.no_waveforms:
                            continue
                        on8 = np.abs(deg / 8.0 - np.round(deg / 8.0)) < 1e-6
                        order = np.argsort(deg[on8])
                        path = os.path.join(HERE, "results", case_name(rpm, zeta))
                        tmp = path + ".tmp"
                        with open(tmp, "w", newline="") as f:
                            cw = csv.writer(f)
                            cw.writerow(["crank_deg", "coupler_bending_ustrain", "coupler_axial_ustrain", "output_bending_ustrain", "output_axial_ustrain"])
                            for i in order:
                                j = np.flatnonzero(on8)[i]
                                cw.writerow([f"{deg[j]:g}"] + [f"{v:.4f}" for v in (u["coupler"][0][j], u["coupler"][1][j], u["output"][0][j], u["output"][1][j])])
                        os.replace(tmp, path)


if __name__ == "__main__":
    main()
