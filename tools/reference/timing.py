"""Peer timing for issue 12: Exudyn's wall time per revolution of the four-bar against ked's.

    python3 tools/reference/timing.py [--elements 1 2 4 8 16 32] [--repeats 3] [--modified-newton] [--csv PATH]

Exudyn: the model of fourbar.py (ANCF cable elements, Newmark trapezoidal rule, index-2
constraints, full Newton or with --modified-newton Exudyn's default modified Newton, relative
tolerance 1e-8; dense LU below 200 DOFs, Eigen sparse LU
from 200 on), 373 rpm, damping ratio 2 % (beta), step 0.16 deg of crank (ked's bundled step),
one revolution (2250 steps) from the rigid-body start, the model built and assembled outside
the timed part; the 2 midspan sensors per link are stored as in the reference runs.

ked: `ked run` of hossne-fourbar-beta.toml with `elements_per_link = n` (quintic elements,
the bundled scene's), its own printed run time divided by its revolutions (the integration
only: from the quasi-static start to the steady state, 0.16 deg steps).

Both are measured in the same run, interleaved, the median of `repeats` each; the machine is
shared, so only the ratios within one run mean much. Writes results/timing.csv.
"""

import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import fourbar  # noqa: E402


def exudyn_rev(n):
    fb = fourbar.FourBar(373, 0.02, n, 0.16)
    s = fb.settings(1)
    t0 = time.perf_counter()
    fb.mbs.SolveDynamic(s)
    return time.perf_counter() - t0, fb.dofs


def ked_rev(ked, n):
    s = open(os.path.join(HERE, "hossne-fourbar-beta.toml")).read()
    s, k = re.subn(r"(?m)^elements_per_link = .*$", f"elements_per_link = {n}", s)
    assert k == 1
    with tempfile.TemporaryDirectory() as tmp:
        scene = os.path.join(tmp, "scene.toml")
        open(scene, "w").write(s)
        r = subprocess.run([ked, "run", scene, "--out", os.path.join(tmp, "out")], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"ked run failed at {n} elements per link:\n{r.stderr}")
        dofs = json.load(open(os.path.join(tmp, "out", "summary.json")))["dofs"]
        m = re.search(r"steady after (\d+) revolutions \((\d+) steps, ([0-9.]+) s\)", r.stdout + r.stderr)
        if not m:
            raise SystemExit(f"cannot read ked's run time:\n{r.stdout}\n{r.stderr}")
        return float(m.group(3)) / int(m.group(1)), dofs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, nargs="*", default=[1, 2, 4, 8, 16, 32])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ked", default=os.path.join(ROOT, "target", "release", "ked"))
    ap.add_argument("--modified-newton", action="store_true", help="Exudyn's modified Newton (its default) instead of full Newton")
    ap.add_argument("--csv", default=os.path.join(HERE, "results", "timing.csv"))
    args = ap.parse_args()
    fourbar.MODIFIED_NEWTON = args.modified_newton
    rows = []
    for n in args.elements:
        ex, kd = [], []
        for _ in range(args.repeats):
            t, dofs = exudyn_rev(n)
            ex.append(t)
            t_ked, ked_dofs = ked_rev(args.ked, n)
            kd.append(t_ked)
        row = (n, dofs, ked_dofs, statistics.median(ex), statistics.median(kd))
        print(f"n {n}: Exudyn {dofs} ODE2 coordinates, {row[3] * 1e3:.0f} ms/rev (runs {[round(x, 3) for x in ex]}); ked {ked_dofs} DOFs, {row[4] * 1e3:.1f} ms/rev (runs {[round(x, 4) for x in kd]})", flush=True)
        rows.append(row)
    with open(args.csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["elements_per_link", "exudyn_ode2_coordinates", "ked_dofs", "exudyn_s_per_rev", "ked_s_per_rev", "exudyn_over_ked"])
        for n, d, kd_, e, k in rows:
            w.writerow([n, d, kd_, f"{e:.4f}", f"{k:.5f}", f"{e / k:.2f}"])
    print()
    print("| elements per link | Exudyn ODE2 coordinates | ked DOFs | Exudyn ms/rev | ked ms/rev | Exudyn / ked |")
    print("|---|---|---|---|---|---|")
    for n, d, kd_, e, k in rows:
        print(f"| {n} | {d} | {kd_} | {e * 1e3:.0f} | {k * 1e3:.1f} | {e / k:.2f} |")


if __name__ == "__main__":
    main()
