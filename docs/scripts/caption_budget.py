#!/usr/bin/env python3
"""The drag that the paper's caption velocities imply, by the channel's x-momentum balance.

The channel is periodic in x and its porous layer damps u_y only, so the fluid's x-momentum
M u_mean changes by the body force M g(t) less what the fiber and the walls take:

    F(t) = D(t) + F_wall(t) = M (g(t) - du_mean/dt),   M = rho * length * height.

Between two caption times t1 < t2 (Figs. 13-15), with g of Eq. (2) linear in t (so its mean
over the interval is its value at the middle),

    mean F = M (g((t1 + t2)/2) - (u2 - u1)/(t2 - t1))   at U = (u1 + u2)/2,

and between consecutive intervals the local exponent of F against U is
ln(F_b/F_a)/ln(U_b/U_a). F holds the walls too (a few N/m, growing more slowly than the
fiber's drag), so it is a bound on what the fiber's drag can do, not the drag itself.

    python3 docs/scripts/caption_budget.py [RUN_DIR ...]

With run directories (paper-flex-*, paper-rigid-*), the same from the run's u_mean at the
caption times, beside the interval means of its own drag_x + wall_force_x (series.csv), which
checks the balance, and of drag_x alone. Standard library only.
"""
import csv
import math
import os
import sys

RHO, LENGTH, HEIGHT = 1000.0, 0.4, 0.09
M = RHO * LENGTH * HEIGHT  # kg per m of depth

CAPTIONS = {
    "paper-flex-3.3": [(0.1, 0.091), (0.3, 0.335), (0.5, 0.616), (1.0, 1.403), (1.3, 1.988), (1.5, 2.428)],
    "paper-flex-5.0": [(1.0, 1.497), (1.5, 2.671), (2.0, 3.644), (3.0, 5.103), (3.8, 6.573), (3.85, 6.586)],
    "paper-flex-8.0": [(1.0, 1.609), (1.3, 2.198), (1.6, 2.780), (1.7, 2.992), (1.8, 3.271), (1.85, 3.455)],
}


def g(t):
    """Eq. (2) [m/s^2]."""
    return 0.8 + 3.0 * t if t <= 3.0 else 9.8


def g_mean(t1, t2):
    """Mean of g over [t1, t2] (exact for the two linear pieces)."""
    def integral(t):
        return 0.8 * t + 1.5 * t * t if t <= 3.0 else 0.8 * 3.0 + 1.5 * 9.0 + 9.8 * (t - 3.0)
    return (integral(t2) - integral(t1)) / (t2 - t1)


def budget(points):
    """[(t1, t2, U, F)] for consecutive points [(t, u)]."""
    out = []
    for (t1, u1), (t2, u2) in zip(points, points[1:]):
        out.append((t1, t2, 0.5 * (u1 + u2), M * (g_mean(t1, t2) - (u2 - u1) / (t2 - t1))))
    return out


def exponents(rows):
    return [math.log(b[3] / a[3]) / math.log(b[2] / a[2])
            if a[3] > 0 and b[3] > 0 and b[2] != a[2] else float("nan")
            for a, b in zip(rows, rows[1:])]


def read_series(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [[float(x) if x else float("nan") for x in row] for row in r if len(row) == len(head)]
    col = {name.split(" [")[0]: i for i, name in enumerate(head)}
    return col, rows


def at(col, rows, name, t):
    """Linear interpolation of column `name` at time t (None past the end)."""
    ti, vi = col["t"], col[name]
    for a, b in zip(rows, rows[1:]):
        if a[ti] <= t <= b[ti]:
            w = (t - a[ti]) / (b[ti] - a[ti]) if b[ti] > a[ti] else 0.0
            return a[vi] + w * (b[vi] - a[vi])
    return None


def interval_mean(col, rows, name, t1, t2):
    """Mean of an interval-mean column (drag_x, wall_force_x) over (t1, t2], weighted by the
    rows' intervals."""
    ti, vi = col["t"], col[name]
    num = den = 0.0
    for a, b in zip(rows, rows[1:]):
        if b[ti] > t1 and b[ti] <= t2 + 1e-12 and math.isfinite(b[vi]):
            dt = b[ti] - max(a[ti], t1)
            num += b[vi] * dt
            den += dt
    return num / den if den > 0 else float("nan")


def show(title, rows, extra=None):
    print(title)
    print("  t1-t2 [s]     U [m/s]   F = M(g - du/dt) [N/m]   exponent to the next" +
          ("   series: drag+walls, drag [N/m]" if extra else ""))
    ex = exponents(rows) + [float("nan")]
    for k, (r, e) in enumerate(zip(rows, ex)):
        line = f"  {r[0]:.2f}-{r[1]:.2f}   {r[2]:7.3f}   {r[3]:10.2f}               {e:6.2f}"
        if extra:
            line += "               %8.2f  %8.2f" % extra[k]
        print(line)


def main():
    for case, pts in CAPTIONS.items():
        show(f"{case}, the paper's captions:", budget(pts))
    for d in sys.argv[1:]:
        name = os.path.basename(os.path.normpath(d))
        pts = CAPTIONS.get(name)
        if pts is None:
            print(f"{d}: no captions for a case named {name}", file=sys.stderr)
            continue
        col, rows = read_series(os.path.join(d, "series.csv"))
        ours = [(t, at(col, rows, "u_mean", t)) for t, _ in pts]
        ours = [p for p in ours if p[1] is not None]
        if len(ours) < 2:
            print(f"{d}: reaches fewer than two caption times")
            continue
        b = budget(ours)
        extra = [(interval_mean(col, rows, "drag_x", t1, t2) + interval_mean(col, rows, "wall_force_x", t1, t2),
                  interval_mean(col, rows, "drag_x", t1, t2)) for t1, t2, _, _ in b]
        show(f"{d}, its u_mean at the caption times:", b, extra)


if __name__ == "__main__":
    main()
