"""Compares ked's midspan strains with the Exudyn reference (results/*.csv from run_reference.py).

    cargo build --release --bin ked
    python3 tools/reference/compare.py [--ked target/release/ked] [--markdown]
    python3 tools/reference/compare.py --mechanism slider-crank    # slider-crank-beta.toml against slidercrank.py's results

For each reference case (speed, damping ratio) it writes a copy of hossne-fourbar-beta.toml with
that speed and rayleigh_beta (and geometric_stiffness on, then off), runs
`ked run SCENE --out TMPDIR --quiet`, reads ked's strains.csv (long format: crank_deg, link,
bending_ustrain, axial_ustrain, every step of the steady revolution) and prints per link:

- the peaks (+/-) of ked over every step, and of the reference over every step (results/cases.csv);
- the largest pointwise difference |ked - ref| over the 8-degree crank angles of the reference
  CSV, relative to the reference's peak magnitude;
- the correlation (Pearson) of the two waveforms at those angles;
- ked's largest elastic deflection over link length (summary.json, with geometric stiffness).
"""

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import fourbar  # noqa: E402
import run_reference  # noqa: E402
import run_slider_crank  # noqa: E402
import slidercrank  # noqa: E402

LINKS = ("coupler", "output")


def scene_text(rpm, zeta, geometric, elements, base="hossne-fourbar-beta.toml", beta_for=fourbar.beta_for):
    """rpm: a number (rpm) or a ked speed string such as "150 rad/s"."""
    speed = rpm if isinstance(rpm, str) else f"{rpm} rpm"
    s = open(os.path.join(HERE, base)).read()
    s, n0 = re.subn(r"(?m)^elements_per_link = .*$", f"elements_per_link = {elements}", s)
    s, n1 = re.subn(r'(?m)^speed = ".*"$', f'speed = "{speed}"', s)
    s, n2 = re.subn(r"(?m)^rayleigh_beta = .*$", f"rayleigh_beta = {beta_for(zeta)!r}", s)
    s, n3 = re.subn(r"(?m)^geometric_stiffness = .*$", f"geometric_stiffness = {'true' if geometric else 'false'}", s)
    if (n0, n1, n2, n3) != (1, 1, 1, 1):
        raise SystemExit(f"{base}: expected one line each of elements_per_link, speed, rayleigh_beta, geometric_stiffness")
    return s


def run_ked(ked, rpm, zeta, geometric, elements, links=LINKS, **scene):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "scene.toml")
        with open(path, "w") as f:
            f.write(scene_text(rpm, zeta, geometric, elements, **scene))
        scene = path
        out = os.path.join(tmp, "out")
        r = subprocess.run([ked, "run", scene, "--out", out, "--quiet"], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"ked run failed (rpm {rpm}, zeta {zeta}, geometric {geometric}):\n{r.stderr}")
        rows = list(csv.DictReader(open(os.path.join(out, "strains.csv"))))
        summary = json.load(open(os.path.join(out, "summary.json")))
    data = {k: {} for k in links}
    for row in rows:
        if row["link"] in data:
            # ked labels the last step of the steady revolution 0 or 360: one angle.
            data[row["link"]][round(float(row["crank_deg"]), 6) % 360.0] = (float(row["bending_ustrain"]), float(row["axial_ustrain"]))
    return data, summary["max_deflection_over_length"]


def reference(rpm, zeta):
    path = os.path.join(HERE, "results", run_reference.case_name(rpm, zeta))
    if not os.path.exists(path):
        return None, None
    rows = list(csv.DictReader(open(path)))
    peaks = None
    summary = os.path.join(HERE, "results", "cases.csv")
    for row in csv.DictReader(open(summary)):
        if (
            float(row["rpm"]) == rpm
            and float(row["zeta"]) == zeta
            and int(row["elements_per_link"]) == run_reference.PRODUCTION_ELEMENTS
            and float(row["step_deg"]) == run_reference.PRODUCTION_STEP
        ):
            peaks = {k: (float(row[f"{k}_bending_max"]), float(row[f"{k}_bending_min"])) for k in LINKS}
    return rows, peaks


def compare(ked_data, ref_rows, ref_peaks, link, col="bending"):
    deg = [float(r["crank_deg"]) for r in ref_rows]
    ref = np.array([float(r[f"{link}_{col}_ustrain"]) for r in ref_rows])
    k_at = []
    for d in deg:
        key = min(ked_data[link], key=lambda x: abs(x - d))
        if abs(key - d) > 1e-6:
            raise SystemExit(f"ked's strains.csv has no sample at {d} deg")
        k_at.append(ked_data[link][key][0 if col == "bending" else 1])
    k_at = np.array(k_at)
    all_k = np.array([v[0 if col == "bending" else 1] for v in ked_data[link].values()])
    ref_peak = max(abs(ref_peaks[link][0]), abs(ref_peaks[link][1])) if (ref_peaks and col == "bending") else np.max(np.abs(ref))
    diff = np.max(np.abs(k_at - ref)) / ref_peak
    corr = float(np.corrcoef(k_at, ref)[0, 1])
    return all_k.max(), all_k.min(), diff, corr


def slider_crank(args):
    """The slider-crank table: ked's rod ("coupler") against the reference's rod, per speed and ratio."""
    elements = args.ked_elements or 2
    print(f"ked: {elements} quintic element(s) per link (slider-crank-beta.toml); reference: {run_slider_crank.PRODUCTION_ELEMENTS} ANCF cable elements, step {run_slider_crank.PRODUCTION_STEP} deg")
    print()
    print("| speed | ζ | ked's deflection / length | reference + / − µε | ked with K_G + / − | max diff / ref peak | corr | ked without K_G + / − | max diff / ref peak | corr |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    scene = dict(base="slider-crank-beta.toml", beta_for=slidercrank.beta_for)
    for zeta in run_slider_crank.ZETAS:
        for speed in run_slider_crank.SPEEDS:
            path = os.path.join(HERE, "results", run_slider_crank.case_name(speed, zeta))
            if not os.path.exists(path):
                print(f"| {speed} | {zeta * 100:g} % | | no reference CSV | | | | | | |")
                continue
            ref = list(csv.DictReader(open(path)))
            rows = [{"crank_deg": r["crank_deg"], "coupler_bending_ustrain": r["rod_bending_ustrain"], "coupler_axial_ustrain": r["rod_axial_ustrain"]} for r in ref]
            peaks = None
            for row in csv.DictReader(open(os.path.join(HERE, "results", "slidercrank-cases.csv"))):
                if row["speed"] == speed and float(row["zeta"]) == zeta and int(row["elements_per_link"]) == run_slider_crank.PRODUCTION_ELEMENTS and float(row["step_deg"]) == run_slider_crank.PRODUCTION_STEP:
                    peaks = {"coupler": (float(row["rod_bending_max"]), float(row["rod_bending_min"]))}
            ked_speed = speed.replace("rpm", " rpm").replace("rad/s", " rad/s")
            with_kg, defl = run_ked(args.ked, ked_speed, zeta, True, elements, links=("coupler",), **scene)
            without, _ = run_ked(args.ked, ked_speed, zeta, False, elements, links=("coupler",), **scene)
            a = compare(with_kg, rows, peaks, "coupler")
            b = compare(without, rows, peaks, "coupler")
            rp = peaks["coupler"]
            print(
                f"| {speed} | {zeta * 100:g} % | {defl * 100:.2f} % | {rp[0]:.1f} / {rp[1]:.1f} | {a[0]:.1f} / {a[1]:.1f} | {a[2] * 100:.1f} % | {a[3]:.3f} "
                f"| {b[0]:.1f} / {b[1]:.1f} | {b[2] * 100:.1f} % | {b[3]:.3f} |",
                flush=True,
            )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ked", default=os.path.join(ROOT, "target", "release", "ked"))
    ap.add_argument("--ked-elements", type=int, default=None, help="ked's elements per link (default: the bundled scenes', 1 quintic for the four-bar, 2 for the slider-crank)")
    ap.add_argument("--rpm", type=int, nargs="*", default=run_reference.SPEEDS)
    ap.add_argument("--mechanism", choices=["fourbar", "slider-crank"], default="fourbar")
    args = ap.parse_args()
    if not os.path.exists(args.ked):
        raise SystemExit(f"{args.ked} not found: cargo build --release --bin ked")
    if args.mechanism == "slider-crank":
        return slider_crank(args)
    args.ked_elements = args.ked_elements or 1
    print(f"ked: {args.ked_elements} quintic element(s) per link; reference: {run_reference.PRODUCTION_ELEMENTS} ANCF cable elements per link, step {run_reference.PRODUCTION_STEP} deg")
    print()
    if not os.path.exists(args.ked):
        raise SystemExit(f"{args.ked} not found: cargo build --release --bin ked")
    print("| rpm | ζ | ked's deflection / length | link | reference + / − | ked with K_G + / − | max diff / ref peak | corr | ked without K_G + / − | max diff / ref peak | corr |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    axial = []
    for zeta in run_reference.ZETAS:
        for rpm in args.rpm:
            rows, peaks = reference(rpm, zeta)
            if rows is None:
                print(f"| {rpm} | {zeta * 100:g} % | | – | no reference CSV | | | | | | |")
                continue
            with_kg, defl = run_ked(args.ked, rpm, zeta, True, args.ked_elements)
            without, _ = run_ked(args.ked, rpm, zeta, False, args.ked_elements)
            for link in LINKS:
                a = compare(with_kg, rows, peaks, link)
                b = compare(without, rows, peaks, link)
                rp = peaks[link] if peaks else (float("nan"), float("nan"))
                print(
                    f"| {rpm} | {zeta * 100:g} % | {defl * 100:.2f} % | {link} | {rp[0]:.1f} / {rp[1]:.1f} | {a[0]:.1f} / {a[1]:.1f} | {a[2] * 100:.1f} % | {a[3]:.3f} "
                    f"| {b[0]:.1f} / {b[1]:.1f} | {b[2] * 100:.1f} % | {b[3]:.3f} |",
                    flush=True,
                )
                ax = compare(with_kg, rows, peaks, link, "axial")
                axial.append((rpm, zeta, link, np.max(np.abs([float(r[f"{link}_axial_ustrain"]) for r in rows])), ax[2], ax[3]))
    print()
    print("Axial midspan strain (ked with K_G against the reference, at the 8° angles):")
    print()
    print("| rpm | ζ | link | reference peak |ε| µε | max diff / ref peak | corr |")
    print("|---|---|---|---|---|---|")
    for rpm, zeta, link, p, d, c in axial:
        print(f"| {rpm} | {zeta * 100:g} % | {link} | {p:.1f} | {d * 100:.1f} % | {c:.3f} |")


if __name__ == "__main__":
    main()
