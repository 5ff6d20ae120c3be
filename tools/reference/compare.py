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


def scene_text(rpm, zeta, geometric, elements, base="hossne-fourbar-beta.toml", beta_for=fourbar.beta_for, extra=()):
    """rpm: a number (rpm) or a ked speed string such as "150 rad/s"; extra: more [effects]
    keys switched on (the nonlinear strain effects)."""
    speed = rpm if isinstance(rpm, str) else f"{rpm} rpm"
    s = open(os.path.join(HERE, base)).read()
    s, n0 = re.subn(r"(?m)^elements_per_link = .*$", f"elements_per_link = {elements}", s)
    s, n1 = re.subn(r'(?m)^speed = ".*"$', f'speed = "{speed}"', s)
    s, n2 = re.subn(r"(?m)^rayleigh_beta = .*$", f"rayleigh_beta = {beta_for(zeta)!r}", s)
    on = "".join(f"\n{k} = true" for k in extra)
    s, n3 = re.subn(r"(?m)^geometric_stiffness = .*$", f"geometric_stiffness = {'true' if geometric else 'false'}{on}", s)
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
    run_ked.last_summary = summary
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


# The nonlinear strain effects, each alone and together (issue 16 item 4): (label, K_G from the
# rigid-body axial force, extra effects). axial_force_stiffness replaces the rigid-body K_G on
# the links it is on (ked's assembly), so it runs with geometric_stiffness on as well.
VARIANTS = [
    ("linear", False, ()),
    ("K_G (rigid-body P)", True, ()),
    ("axial_force_stiffness", True, ("axial_force_stiffness",)),
    ("K_G + foreshortening", True, ("foreshortening",)),
    ("K_G + quartic_strain", True, ("quartic_strain",)),
    ("all three", True, ("axial_force_stiffness", "foreshortening", "quartic_strain")),
]


def run_timed(ked, rpm, zeta, geometric, elements, extra, repeats, **scene):
    """ked's strains and its median wall time over `repeats` runs of `ked run` (seconds)."""
    import time

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        data, defl = run_ked(ked, rpm, zeta, geometric, elements, extra=extra, **scene)
        times.append(time.perf_counter() - t0)
    times.sort()
    return data, defl, times[len(times) // 2], run_ked.last_summary


def terms_table(args):
    """Each nonlinear strain effect switched on alone and all together against the reference."""
    fourbar_case = args.mechanism == "fourbar"
    links = LINKS if fourbar_case else ("coupler",)
    scene = {} if fourbar_case else dict(base="slider-crank-beta.toml", beta_for=slidercrank.beta_for)
    elements = args.ked_elements or (1 if fourbar_case else 2)
    print(f"ked: {elements} quintic element(s) per link; wall time of `ked run` (median of {args.repeats}) against the linear-with-K_G run")
    print()
    print("| speed | ζ | variant | link | reference + / − | ked + / − | peak diff | max diff / ref peak | corr | Newton it./step | run time × |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    speeds = args.rpm if fourbar_case else ["150rad/s"]
    for zeta in args.zetas:
        for speed in speeds:
            if fourbar_case:
                rows, peaks = reference(speed, zeta)
                ked_speed = speed
            else:
                path = os.path.join(HERE, "results", run_slider_crank.case_name(speed, zeta))
                ref = list(csv.DictReader(open(path)))
                rows = [{"crank_deg": r["crank_deg"], "coupler_bending_ustrain": r["rod_bending_ustrain"], "coupler_axial_ustrain": r["rod_axial_ustrain"]} for r in ref]
                peaks = None
                for row in csv.DictReader(open(os.path.join(HERE, "results", "slidercrank-cases.csv"))):
                    if row["speed"] == speed and float(row["zeta"]) == zeta and int(row["elements_per_link"]) == run_slider_crank.PRODUCTION_ELEMENTS and float(row["step_deg"]) == run_slider_crank.PRODUCTION_STEP:
                        peaks = {"coupler": (float(row["rod_bending_max"]), float(row["rod_bending_min"]))}
                ked_speed = speed.replace("rad/s", " rad/s")
            if rows is None:
                continue
            base_time = None
            for label, geometric, extra in VARIANTS:
                try:
                    data, _, wall, summary = run_timed(args.ked, ked_speed, zeta, geometric, elements, extra, args.repeats, links=links, **scene)
                except SystemExit as e:
                    reason = str(e).strip().splitlines()[-1].replace("|", "/")[:160]
                    print(f"| {speed} | {zeta * 100:g} % | {label} | – | ked failed: {reason} | | | | | | |", flush=True)
                    continue
                if label.startswith("K_G (rigid"):
                    base_time = wall
                newton = summary.get("newton_iterations_per_step")
                for link in links:
                    a = compare(data, rows, peaks, link)
                    rp = peaks[link]
                    ref_peak = max(abs(rp[0]), abs(rp[1]))
                    ked_peak = max(abs(a[0]), abs(a[1]))
                    print(
                        f"| {speed} | {zeta * 100:g} % | {label} | {link} | {rp[0]:.1f} / {rp[1]:.1f} | {a[0]:.1f} / {a[1]:.1f} | {(ked_peak - ref_peak) / ref_peak * 100:+.1f} % "
                        f"| {a[2] * 100:.1f} % | {a[3]:.3f} | {'' if newton is None else f'{newton:.2f}'} | {'' if base_time is None else f'{wall / base_time:.2f}'} |",
                        flush=True,
                    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ked", default=os.path.join(ROOT, "target", "release", "ked"))
    ap.add_argument("--ked-elements", type=int, default=None, help="ked's elements per link (default: the bundled scenes', 1 quintic for the four-bar, 2 for the slider-crank)")
    ap.add_argument("--rpm", type=int, nargs="*", default=run_reference.SPEEDS)
    ap.add_argument("--mechanism", choices=["fourbar", "slider-crank"], default="fourbar")
    ap.add_argument("--terms", action="store_true", help="the nonlinear strain effects alone and together (issue 16 item 4)")
    ap.add_argument("--zetas", type=float, nargs="*", default=[0.02])
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    if args.terms:
        if not os.path.exists(args.ked):
            raise SystemExit(f"{args.ked} not found: cargo build --release --bin ked")
        return terms_table(args)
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
