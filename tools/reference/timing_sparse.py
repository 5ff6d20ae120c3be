"""Peer timing for issue 12's sparse core: Exudyn's wall time per revolution of the four-bar
against ked's dense and sparse step loops, interleaved in one run.

    cargo bench -p ked-runtime --bench sparse_scaling --no-run   # builds the bench binary
    python3 tools/reference/timing_sparse.py --bench target/release/deps/sparse_scaling-HASH [--elements 16 32] [--repeats 3]

Exudyn: as timing.py (fourbar.py: ANCF cable elements, Newmark trapezoidal rule, 0.16 deg
steps, one revolution from the rigid-body start, the model built outside the timed part),
with full Newton and with Exudyn's modified Newton (its default; it reuses the Jacobian).

ked: one revolution (2250 Newmark steps, 0.16 deg) of the bundled thesis scene with
`elements_per_link = n`, from the bench `sparse_scaling` run with `--elements n --repeats 1
--json` (its dense and sparse step loops, the integrator started outside the timed part).

For each repeat: Exudyn full Newton, Exudyn modified Newton, ked; the medians are printed.
The machine is shared, so only the ratios within one run mean much.
"""

import argparse
import json
import statistics
import subprocess

import fourbar
from timing import exudyn_rev


def ked_bench(bench, n):
    r = subprocess.run([bench, "--elements", str(n), "--repeats", "1", "--json"], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", required=True, help="the sparse_scaling bench binary")
    ap.add_argument("--elements", type=int, nargs="*", default=[16, 32])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for n in args.elements:
        full, modified, dense, sparse = [], [], [], []
        for _ in range(args.repeats):
            fourbar.MODIFIED_NEWTON = False
            t, dofs = exudyn_rev(n)
            full.append(t)
            fourbar.MODIFIED_NEWTON = True
            modified.append(exudyn_rev(n)[0])
            k = ked_bench(args.bench, n)
            dense.append(k["dense_s"])
            sparse.append(k["sparse_s"])
        row = (n, dofs, k["dofs"], *(statistics.median(v) for v in (full, modified, dense, sparse)))
        print(f"n {n}: Exudyn full {full}, modified {modified}; ked dense {dense}, sparse {sparse}", flush=True)
        rows.append(row)
    print()
    print("| elements per link | Exudyn ODE2 coordinates | ked DOFs | Exudyn full Newton, ms/rev | Exudyn modified Newton, ms/rev | ked dense, ms/rev | ked sparse, ms/rev | best Exudyn / ked sparse |")
    print("|---|---|---|---|---|---|---|---|")
    for n, d, kd, f, m, de, sp in rows:
        print(f"| {n} | {d} | {kd} | {f * 1e3:.0f} | {m * 1e3:.0f} | {de * 1e3:.0f} | {sp * 1e3:.0f} | {min(f, m) / sp:.2f} |")


if __name__ == "__main__":
    main()
