#!/usr/bin/env python3
"""Which change of a case moves its numbers by more than the run-to-run spread, and by how much.

    python3 docs/scripts/discriminate.py --group RUN ... --candidate RUN ... \\
        [--at 0.1,0.3,0.5,1.0,1.3,1.5] [--window 0.1] [--paper 0.1:0.091,0.3:0.335,...]

The group is one case run several times with a perturbation far below any physical scale (the
fiber moved by 1e-9 m: `--set "fiber.0.center=[0.100000001,0.045]"`); each candidate is the
same case with one key changed (the porous layer, the wall image, c_m, the time step, ...).
At each time of `--at` (the paper's caption times by default) the script gives, per quantity,
the group's mean and its range (max - min) in % of the mean, and each candidate's difference
from the group's mean in %; a difference is marked `*` where the candidate lies outside the
group's [min, max] by more than the range itself (the criterion of nudge_spread.py), that is,
where the change moved the number by more than the flow's own spread, and by at least the
floor (`--floor`, 0.5 % by default; `--floor-end`, 0.01 L): before the wake sheds the nudged
runs agree to rounding, so that any change of the scheme lies outside their band by its
truncation error alone. The quantities:

* u_mean at t (interpolated between rows) [m/s], beside the paper's value (`--paper`);
* the fiber drag (drag_x) and the wall force (wall_force_x), each the mean over the
  `--window` seconds that end at t [N/m] (each row's value is the mean over the interval
  that ends at it, so the window's mean weights each row by its overlap);
* the first fiber end's y at t, as (y - group mean) / L (a difference in units of the fiber
  length, not in %).

Then, per candidate, the largest marked difference of each quantity (the answer to "by how
much"), and the mode changes of every run from its `summary.json` (`fibersph analyze RUN`).
Each RUN is a run directory with `series.csv` and `case.toml`.
"""
import argparse
import csv
import math
import os

from nudge_spread import length as fiber_length  # the fiber length from case.toml
from nudge_spread import modes  # the mode changes from summary.json

COLUMNS = {
    "u": "u_mean [m/s]",
    "drag": "drag_x [N/m]",
    "wall": "wall_force_x [N/m]",
    "end": "end1_y [m]",
}


def load(run):
    """The rows of a run's series.csv as (t, {quantity: value}); a cut-short row is skipped."""
    rows = []
    with open(os.path.join(run, "series.csv")) as f:
        for r in csv.DictReader(f):
            try:
                t = float(r["t [s]"])
                v = {q: float(r.get(c) or "nan") for q, c in COLUMNS.items()}
            except (KeyError, ValueError, TypeError):
                continue
            rows.append((t, v))
    return rows


def at(rows, t, q):
    """Quantity q interpolated to time t (None past the run's end)."""
    for (ta, a), (tb, b) in zip(rows, rows[1:]):
        if ta <= t <= tb:
            w = (t - ta) / (tb - ta) if tb > ta else 1.0
            return a[q] + w * (b[q] - a[q])
    if rows and 0.0 <= t - rows[-1][0] < 1e-4:
        return rows[-1][1][q]  # a run that stopped a step short of t
    return None


def window_mean(rows, t0, t1, q):
    """Mean of q over (t0, t1], each row's value held over the interval that ends at it."""
    num, den = 0.0, 0.0
    for (ta, _), (tb, b) in zip(rows, rows[1:]):
        overlap = min(tb, t1) - max(ta, t0)
        if overlap > 0.0 and math.isfinite(b[q]):
            num += b[q] * overlap
            den += overlap
    return num / den if den >= 0.5 * (t1 - t0) else None


def values(rows, t, window):
    t0 = max(0.0, t - window)
    return {
        "u": at(rows, t, "u"),
        "drag": window_mean(rows, t0, t, "drag"),
        "wall": window_mean(rows, t0, t, "wall"),
        "end": at(rows, t, "end"),
    }


def name(run):
    return os.path.basename(os.path.normpath(run))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--group", nargs="+", required=True, help="the nudged runs (at least 2)")
    ap.add_argument("--candidate", nargs="*", default=[], help="runs with one key changed")
    ap.add_argument("--at", default="0.1,0.3,0.5,1.0,1.3,1.5", help="times [s], comma-separated")
    ap.add_argument("--window", type=float, default=0.1, help="the forces' averaging window [s]")
    ap.add_argument(
        "--paper",
        default="0.1:0.091,0.3:0.335,0.5:0.616,1.0:1.403,1.3:1.988,1.5:2.428",
        help="the paper's u_mean at times, t:u comma-separated (default: the 3.3 cm case's "
        "captions); empty for none",
    )
    ap.add_argument("--floor", type=float, default=0.5, help="smallest marked difference [%%]")
    ap.add_argument(
        "--floor-end", type=float, default=0.01, help="smallest marked end difference [L]"
    )
    a = ap.parse_args()
    if len(a.group) < 2:
        ap.error("--group needs at least two runs: a spread of one run is zero")
    times = [float(s) for s in a.at.split(",") if s.strip()]
    paper = dict(
        (float(k), float(v)) for k, v in (p.split(":") for p in a.paper.split(",") if p.strip())
    )
    group = [load(r) for r in a.group]
    cands = [(name(r), load(r)) for r in a.candidate]
    L = fiber_length(a.group[0])

    labels = {
        "u": "u_mean at t",
        "drag": f"fiber drag over the {a.window:g} s to t",
        "wall": f"wall force over the {a.window:g} s to t",
        "end": "first end's y at t, (y − group mean) / L",
    }
    worst = {n: {q: (0.0, None) for q in COLUMNS} for n, _ in cands}
    for q in COLUMNS:
        print(f"### {labels[q]}\n")
        print("| run | " + " | ".join(f"t = {t:g} s" for t in times) + " |")
        print("|---" * (len(times) + 1) + "|")
        stats = []
        for t in times:
            g = [values(rows, t, a.window)[q] for rows in group]
            if any(v is None or not math.isfinite(v) for v in g):
                stats.append(None)
                continue
            lo, hi = min(g), max(g)
            stats.append((sum(g) / len(g), lo, hi))
        unit = "m/s" if q == "u" else ("m" if q == "end" else "N/m")

        def cell_group(s):
            if s is None:
                return "–"
            mean, lo, hi = s
            if q == "end":
                return f"{mean:.5f} {unit}, range {(hi - lo) / L:.3f} L"
            return f"{mean:.4g} {unit} ± {50.0 * (hi - lo) / abs(mean):.2f} %"

        print(f"| group of {len(group)} (mean, ± half range) | " + " | ".join(cell_group(s) for s in stats) + " |")
        if q == "u" and paper:
            cells = []
            for t, s in zip(times, stats):
                if t in paper and s is not None:
                    cells.append(f"{paper[t]:.3f} ({100.0 * (s[0] - paper[t]) / paper[t]:+.1f} %)")
                else:
                    cells.append("–")
            print("| the paper (group's difference) | " + " | ".join(cells) + " |")
        for n, rows in cands:
            cells = []
            for t, s in zip(times, stats):
                v = values(rows, t, a.window)[q]
                if s is None or v is None or not math.isfinite(v):
                    cells.append("–")
                    continue
                mean, lo, hi = s
                rng = hi - lo
                d = (v - mean) / L if q == "end" else 100.0 * (v - mean) / abs(mean)
                floor = a.floor_end if q == "end" else a.floor
                beyond = (v < lo - rng or v > hi + rng) and abs(d) >= floor
                cells.append(f"{d:+.3f}{'*' if beyond else ''}" if q == "end" else f"{d:+.2f} %{'*' if beyond else ''}")
                if beyond and abs(d) > abs(worst[n][q][0]):
                    worst[n][q] = (d, t)
            print(f"| {n} | " + " | ".join(cells) + " |")
        print()
    print("### Beyond the spread: the largest marked difference of each candidate\n")
    print("| candidate | u_mean | fiber drag | wall force | end's y / L |")
    print("|---|---|---|---|---|")
    for n, _ in cands:
        cells = []
        for q in COLUMNS:
            d, t = worst[n][q]
            if t is None:
                cells.append("inside")
            elif q == "end":
                cells.append(f"{d:+.3f} L at {t:g} s")
            else:
                cells.append(f"{d:+.2f} % at {t:g} s")
        print(f"| {n} | " + " | ".join(cells) + " |")
    print("\nmode changes:")
    for r in a.group + a.candidate:
        print(f"  {name(r)}: {modes(r)}")


if __name__ == "__main__":
    main()
