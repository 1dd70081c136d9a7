#!/usr/bin/env python3
"""A flexible fiber's swing, drag exponent, drag at chosen speeds and swing frequency, from a
run's (or a record's) series.csv: the figures of docs/fluid-fidelity.md, "The held midpoint:
a pin or a clamp". Standard library only.

usage: fiber_events.py RUN_DIR LENGTH_M [--stride N] [--beta U0,U1]

  --stride N   read every N-th row (10 with 1 ms rows compares with a record's 10 ms rows)
  --beta U0,U1 the range of u_mean [m/s] of the drag exponent (default 0.2,1.5)

Prints, per 0.5 m/s of u_mean, the largest swing of an end over L (detrended peak-to-peak of
end1_y or end2_y over 0.1 s, as `fibersph analyze` reads it), the exponent beta of D/L_y and
of D over the range (least squares on 10 ms means), the mean drag within +-0.05 m/s of u =
0.5, 1.0, ..., 3.0 m/s, the closest approach of the two ends from t = 1.6 s, the lift's
detrended RMS over each 0.1 s (and over the mean drag there), and over 0.2 s
windows from t = 0.8 s the dominant frequencies (above 8 Hz, 5 Hz apart) of the lift drag_y
and of end1_y with the Strouhal number f L_y / u.
"""
import csv, math, sys


def read(path, stride):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [row for i, row in enumerate(r) if i % stride == 0]
    col = {h.split(" [")[0]: k for k, h in enumerate(head)}
    return {name: [float(row[k]) if row[k] else math.nan for row in rows]
            for name, k in col.items()}


def detrended(t, v):
    n = len(t)
    mt, mv = sum(t) / n, sum(v) / n
    stt = sum((a - mt) ** 2 for a in t)
    k = sum((a - mt) * (b - mv) for a, b in zip(t, v)) / stt if stt > 0 else 0.0
    return [b - mv - k * (a - mt) for a, b in zip(t, v)]


def fit(x, y):
    """Slope of log y against log x."""
    lx, ly = [math.log(a) for a in x], [math.log(b) for b in y]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def dominant(t, v):
    """Frequency [Hz] of the largest Hann-windowed DFT peak above 8 Hz (resolution 1/T)."""
    r = detrended(t, v)
    n, span = len(t), t[-1] - t[0] + (t[1] - t[0])
    w = [0.5 - 0.5 * math.cos(2 * math.pi * i / (n - 1)) for i in range(n)]
    best, fbest = -1.0, 0.0
    k = 1
    while k / span <= 0.5 * n / span:
        f = k / span
        if f >= 8:
            c = sum(wi * ri * math.cos(2 * math.pi * f * (ti - t[0])) for wi, ri, ti in zip(w, r, t))
            s = sum(wi * ri * math.sin(2 * math.pi * f * (ti - t[0])) for wi, ri, ti in zip(w, r, t))
            if c * c + s * s > best:
                best, fbest = c * c + s * s, f
        k += 1
    return fbest


def main():
    args = sys.argv[1:]
    if len(args) < 2:
        sys.exit(__doc__)
    run, length = args[0], float(args[1])
    stride = int(args[args.index("--stride") + 1]) if "--stride" in args else 1
    u0, u1 = (map(float, args[args.index("--beta") + 1].split(","))
              if "--beta" in args else (0.2, 1.5))
    s = read(run + "/series.csv", stride)
    t, u = s["t"], s["u_mean"]
    n = len(t)

    # The swing of analyze (modes::swing): over 0.1 s around each row, the larger end.
    swing = []
    lo = hi = 0
    for i in range(n):
        while t[lo] < t[i] - 0.05:
            lo += 1
        while hi < n and t[hi] <= t[i] + 0.05:
            hi += 1
        best = 0.0
        if hi - lo >= 5:
            for e in ("end1_y", "end2_y"):
                r = detrended(t[lo:hi], s[e][lo:hi])
                best = max(best, max(r) - min(r))
        swing.append(best / length)
    bins = []
    b = 0.0
    while b < max(u):
        vals = [w for w, v in zip(swing, u) if b <= v < b + 0.5]
        if vals:
            bins.append(f"{max(vals):.2f}")
        b += 0.5
    print(f"{run} (every {stride} rows, to t = {t[-1]:.3f} s, u_mean {u[-1]:.3f} m/s)")
    print("  swing / L per 0.5 m/s from 0:", " / ".join(bins))

    # beta on 10 ms means.
    means = {}
    for ti, ui, d, ly in zip(t, u, s["drag_x"], s["profile_length"]):
        means.setdefault(int(ti / 0.01), []).append((ui, d, ly))
    pts = [tuple(sum(c) / len(g) for c in zip(*g)) for g in means.values()]
    pts = [p for p in pts if u0 <= p[0] <= u1 and p[1] > 0]
    if len(pts) > 2:
        us = [p[0] for p in pts]
        print(f"  beta over U = {u0}-{u1} m/s ({len(pts)} means): "
              f"D/L_y {fit(us, [p[1] / p[2] for p in pts]):.3f}, D {fit(us, [p[1] for p in pts]):.3f}")

    out = []
    for k in range(1, 7):
        sel = [d for d, v in zip(s["drag_x"], u) if abs(v - 0.5 * k) < 0.05]
        out.append(f"{sum(sel) / len(sel):.1f}" if sel else "-")
    print("  drag at u = 0.5 / 1.0 / ... / 3.0 m/s [N/m]:", " / ".join(out))
    sep = [math.hypot(a - b, c - d) for a, b, c, d, ti in
           zip(s["end1_x"], s["end2_x"], s["end1_y"], s["end2_y"], t) if ti >= 1.6]
    if sep:
        print(f"  ends' closest approach from t = 1.6 s: {min(sep) / length:.3f} L")

    # The lift's growth: its detrended RMS over each 0.1 s, against the mean drag there.
    rows = []
    t0 = 0.0
    while t0 + 0.1 <= t[-1] + 1e-9:
        idx = [i for i in range(n) if t0 <= t[i] < t0 + 0.1]
        if len(idx) >= 5:
            r = detrended([t[i] for i in idx], [s["drag_y"][i] for i in idx])
            rms = math.sqrt(sum(x * x for x in r) / len(r))
            dm = sum(s["drag_x"][i] for i in idx) / len(idx)
            um = sum(u[i] for i in idx) / len(idx)
            rows.append(f"{t0:.1f} s, u {um:.2f}: {rms:.2f} N/m ({rms / dm:.3f})")
        t0 += 0.1
    print("  lift RMS per 0.1 s (over the mean drag):", "; ".join(rows))

    print("  window [s] | u [m/s] | f lift [Hz] | f end [Hz] | St on L_y")
    t0 = 0.8
    while t0 + 0.2 <= t[-1] + 1e-9:
        idx = [i for i in range(n) if t0 <= t[i] < t0 + 0.2]
        if len(idx) >= 20:
            tt = [t[i] for i in idx]
            fl = dominant(tt, [s["drag_y"][i] for i in idx])
            fe = dominant(tt, [s["end1_y"][i] for i in idx])
            um = sum(u[i] for i in idx) / len(idx)
            ly = sum(s["profile_length"][i] for i in idx) / len(idx)
            print(f"  {t0:.1f}-{t0 + 0.2:.1f} | {um:.2f} | {fl:.0f} | {fe:.0f} | {fl * ly / um:.2f}")
        t0 += 0.1


if __name__ == "__main__":
    main()
