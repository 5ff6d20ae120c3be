"""Natural frequencies of the Exudyn model at rest (crank locked), to set beside `ked modes`' elastic ones.

    python3 tools/reference/modes.py [--elements 9] [--angles 0 90 180 270]

A check of the model's masses and stiffnesses, independent of the dynamics: the crank is held
by a position-level constraint, and Exudyn's ComputeODE2Eigenvalues projects the mass and
stiffness onto the constraints' null space (dense SVD).
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fourbar  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, default=9)
    ap.add_argument("--angles", type=float, nargs="*", default=[0, 90, 180, 270])
    args = ap.parse_args()
    for deg in args.angles:
        fb = fourbar.FourBar(0.0, 0.0, args.elements, 0.16, rigid_start_deg=deg, locked=True)
        f, _ = fb.mbs.ComputeODE2Eigenvalues(convert2Frequencies=True, computeComplexEigenvalues=False)
        f = np.sort(np.asarray(f))
        f = f[f > 1.0][:4]
        print(f"crank {deg:g} deg, {args.elements} elements per link: " + ", ".join(f"{x:.2f} Hz" for x in f))


if __name__ == "__main__":
    main()
