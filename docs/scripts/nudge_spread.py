#!/usr/bin/env python3
"""Is a candidate run inside the run-to-run spread of a group of nudged runs?

    python3 docs/scripts/nudge_spread.py --window 0.1 --group RUN ... --candidate RUN ...

Each RUN is a run directory (its `series.csv`, and `summary.json` if `fibersph analyze` has
been run on it). The group is the same case run several times with a perturbation far below
any physical scale (the fiber moved by 1e-9 m, `--set "fiber.0.center=[0.100000001,0.045]"`):
their differences are the flow's own spread, which grows once the wake sheds. Per window of
`--window` seconds the script gives, for the group, the range (max - min) of the mean drag
over the window, of u_mean at the window's end and of the first fiber end's y over the fiber
length; and for each candidate its distance from the group's mean in units of that range
(|candidate - mean| / range; a candidate inside the group's band is at most about 0.5, and
"out" marks a window where it lies outside the group's [min, max] by more than the range
itself). Then the mode changes of every run (from `summary.json`), side by side.

A row's drag is the mean over the interval that ends at it (in a run's own 1 ms rows as in a
record thinned with its impulse kept): the window's mean weights each row by its interval's
overlap with the window, and u_mean and the end's y are interpolated to the window's end, so
runs written at different row spacings, whose rows fall at different times, compare.
"""
import argparse
import csv
import json
import math
import os


def load(run):
    rows = []
    with open(os.path.join(run, "series.csv")) as f:
        for r in csv.DictReader(f):
            try:
                rows.append(
                    (
                        float(r["t [s]"]),
                        float(r["u_mean [m/s]"]),
                        float(r["drag_x [N/m]"] or "nan"),
                        float(r.get("end1_y [m]") or "nan"),
                    )
                )
            except (KeyError, ValueError):
                pass  # a row cut short by a writer still running
    return rows


def length(run):
    with open(os.path.join(run, "case.toml")) as f:
        in_fiber = False
        for line in f:
            s = line.strip()
            if s.startswith("[[fiber]]"):
                in_fiber = True
            elif in_fiber and s.startswith("length"):
                return float(s.split("=")[1].split("#")[0])
    return float("nan")


def window_values(rows, t0, t1):
    """Mean drag over (t0, t1] (each row's drag held over the interval that ends at it, and
    weighted by its overlap with the window); u_mean and end1_y interpolated to t1."""
    num, den, at_end = 0.0, 0.0, None
    for (ta, ua, _, ea), (tb, ub, d, eb) in zip(rows, rows[1:]):
        overlap = min(tb, t1) - max(ta, t0)
        if overlap > 0.0 and math.isfinite(d):
            num += d * overlap
            den += overlap
        if ta <= t1 <= tb and at_end is None:
            w = (t1 - ta) / (tb - ta) if tb > ta else 1.0
            at_end = (ua + w * (ub - ua), ea + w * (eb - ea))
    if at_end is None and rows and 0.0 <= t1 - rows[-1][0] < 1e-4:
        at_end = (rows[-1][1], rows[-1][3])  # a run that stopped a step short of t1
    if den < 0.5 * (t1 - t0) or at_end is None:
        return None
    return num / den, at_end[0], at_end[1]


def modes(run):
    try:
        with open(os.path.join(run, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):
        return "no summary.json (run `fibersph analyze` on it)"
    return ", ".join(
        f"{m['mode']} t = {m['t_start']:.3f} s u = {m['u_start']:.2f}" for m in s.get("modes", [])
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--window", type=float, default=0.1, help="window length [s]")
    ap.add_argument("--group", nargs="+", required=True, help="the nudged runs (at least 2)")
    ap.add_argument("--candidate", nargs="*", default=[], help="runs to place in the spread")
    ap.add_argument(
        "--from",
        dest="t_from",
        type=float,
        default=0.0,
        help="the largest distances are taken over the windows from this time [s] (before "
        "the wake sheds the nudged runs agree to rounding, and any change of the scheme is "
        "'out' by its truncation error alone)",
    )
    a = ap.parse_args()
    if len(a.group) < 2:
        ap.error("--group needs at least two runs: a spread of one run is zero")
    group = {r: load(r) for r in a.group}
    cands = {r: load(r) for r in a.candidate}
    L = length(a.group[0])
    t_end = min(rows[-1][0] for rows in list(group.values()) + list(cands.values()))
    names = [os.path.basename(os.path.normpath(r)) for r in a.candidate]
    head = "| window [s] | drag range / mean | u_mean range / mean | end y range / L |"
    head += "".join(f" {n}: drag, u, end y |" for n in names)
    print(head)
    print("|---" * (4 + len(names)) + "|")
    n_win = int(math.floor((t_end + 1e-4) / a.window))
    worst = {n: [0.0, 0.0, 0.0] for n in names}
    for k in range(n_win):
        t0, t1 = k * a.window, (k + 1) * a.window
        g = [window_values(rows, t0, t1) for rows in group.values()]
        if any(v is None for v in g):
            continue
        cols = list(zip(*g))
        lo = [min(c) for c in cols]
        hi = [max(c) for c in cols]
        mean = [sum(c) / len(c) for c in cols]
        rng = [h - l for h, l in zip(hi, lo)]
        line = (
            f"| {t0:.2f}–{t1:.2f} | {rng[0] / abs(mean[0]):.2e} | {rng[1] / abs(mean[1]):.2e} "
            f"| {rng[2] / L:.2e} |"
        )
        for n, rows in zip(names, cands.values()):
            v = window_values(rows, t0, t1)
            if v is None:
                line += " – |"
                continue
            parts = []
            for q in range(3):
                d = abs(v[q] - mean[q]) / rng[q] if rng[q] > 0 else float("inf")
                out = v[q] < lo[q] - rng[q] or v[q] > hi[q] + rng[q]
                if t0 >= a.t_from - 1e-12:
                    worst[n][q] = max(worst[n][q], d)
                parts.append(f"{d:.2f}{' out' if out else ''}")
            line += " " + ", ".join(parts) + " |"
        print(line)
    print()
    for n in names:
        w = worst[n]
        print(
            f"{n}: largest distance from the group's mean in units of its range "
            f"(windows from {a.t_from} s): "
            f"drag {w[0]:.2f}, u_mean {w[1]:.2f}, end y {w[2]:.2f}"
        )
    print("\nmode changes:")
    for r in a.group + a.candidate:
        print(f"  {r}: {modes(r)}")


if __name__ == "__main__":
    main()
