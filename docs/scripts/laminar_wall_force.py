#!/usr/bin/env python3
"""The force a laminar Stokes layer would put on the channel's walls under a run's own u_mean(t).

Outside thin wall layers the channel flow is a plug, u_mean(t). Under it each wall carries a
Stokes layer: with the plug velocity U(t) (U(0) = 0) the laminar wall shear stress is

    tau(t) = mu * integral_0^t U'(s) / sqrt(pi nu (t - s)) ds

(Duhamel's integral of the impulsively started plate), as long as sqrt(nu t) is small beside
the channel height (0.6 mm at t = 0.1 s, 2 mm at 1 s against 90 mm). Both walls of length L
give F = 2 L tau [N per m of depth], the `wall_force_x` of `series.csv` for a laminar wall.
The integral is summed over the rows of `series.csv` with each row's increment of u_mean at
the middle of its interval: a few per cent below the exact value (against the exact start-up
solution of `fibersph validate channel`, within 4 % at t = 0.37 s).

    python3 docs/scripts/laminar_wall_force.py RUN_DIR [RUN_DIR ...]

prints, for each run, the time at which u_mean first reaches 0.5 / 1.0 / 1.5 / 2.0 m/s, the
run's wall force there (mean over the 0.02 s about it) and the laminar one. mu, rho and L are
read from the run's case.toml. Standard library only.
"""
import csv
import math
import os
import re
import sys

LEVELS = (0.5, 1.0, 1.5, 2.0)
WINDOW = 0.02


def case_value(text, section, key, default):
    """The number `key` of `[section]` in a case.toml (a small reader: no TOML module needed)."""
    m = re.search(r"^\[" + re.escape(section) + r"\](.*?)(?=^\[|\Z)", text, re.S | re.M)
    if not m:
        return default
    k = re.search(r"^" + re.escape(key) + r"\s*=\s*([-+0-9.eE]+)", m.group(1), re.M)
    return float(k.group(1)) if k else default


def series(path):
    with open(path, newline="") as f:
        rows = csv.reader(f)
        head = [c.split(" [")[0] for c in next(rows)]
        cols = {n: [] for n in head}
        for row in rows:
            if len(row) != len(head):
                continue
            for n, v in zip(head, row):
                cols[n].append(float(v) if v else float("nan"))
    return cols


def main(dirs):
    for d in dirs:
        text = open(os.path.join(d, "case.toml")).read()
        mu = case_value(text, "fluid", "viscosity", 0.004)
        rho = case_value(text, "fluid", "density", 1000.0)
        length = case_value(text, "domain", "length", 0.4)
        nu = mu / rho
        s = series(os.path.join(d, "series.csv"))
        t, u, wall = s["t"], s["u_mean"], s["wall_force_x"]
        print(f"{d}: mu = {mu} Pa s, nu = {nu:.3g} m^2/s, L = {length} m")
        print("  u_mean [m/s]   t [s]   run's wall force [N/m]   laminar [N/m]   ratio")
        for level in LEVELS:
            k = next((i for i, v in enumerate(u) if v >= level), None)
            if k is None:
                print(f"  {level:12.2f}   not reached")
                continue
            tk = t[k]
            tau = 0.0
            for j in range(1, k + 1):
                mid = 0.5 * (t[j] + t[j - 1])
                if tk > mid:
                    tau += mu * (u[j] - u[j - 1]) / math.sqrt(math.pi * nu * (tk - mid))
            laminar = 2.0 * length * tau
            near = [w for ti, w in zip(t, wall) if abs(ti - tk) <= 0.5 * WINDOW]
            run = sum(near) / len(near)
            print(f"  {level:12.2f}   {tk:6.3f}   {run:22.3f}   {laminar:13.3f}   {run / laminar:5.2f}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
