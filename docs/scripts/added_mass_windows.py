#!/usr/bin/env python3
"""The drag of a rigid plate across the channel against its added mass, window by window
(docs/fluid-fidelity.md, "The excess in time").

Usage: added_mass_windows.py [--every S] RUN_DIR...

RUN_DIR: a run of `fibersph validate added-mass` (or of `fibersph run` with the same
overrides) to any t_end: its series.csv, fiber.csv and case.toml. For consecutive windows of
S seconds (default 0.004) from t = 2 ms, prints the mean SPH drag over rho J dU/dt - 1 with
dU/dt from u_mean over the window, J = -(2H^2/pi) ln cos(pi l/2H) for the plate's length
l = L and for the extent of the fiber's particle row l = N ds (N particles, spacing ds: each
carries one spacing). Standard library only (Python 3.11+)."""
import csv, math, sys, tomllib


def added_area(length, height):
    return -(2 * height * height / math.pi) * math.log(math.cos(math.pi * length / (2 * height)))


def columns(path, *names):
    rows = list(csv.DictReader(open(path)))
    key = lambda n: next(k for k in rows[0] if k.split(' [')[0] == n)
    return [[float(r[key(n)]) for r in rows] for n in names]


def main(argv):
    every = 0.004
    if argv[:1] == ['--every']:
        every, argv = float(argv[1]), argv[2:]
    if not argv:
        sys.exit(__doc__)
    for d in argv:
        case = tomllib.load(open(d + '/case.toml', 'rb'))
        height, rho = case['domain']['height'], case['fluid']['density']
        length = case['fiber'][0]['length']
        index, y = columns(d + '/fiber.csv', 'index', 'y')
        n = int(max(index)) + 1
        ys = sorted(set(y[:n]))
        extent = n * (ys[-1] - ys[0]) / (n - 1)
        t, u, drag = columns(d + '/series.csv', 't', 'u_mean', 'drag_x')
        out, lo = [], 0.002
        while lo + every <= t[-1] + 1e-9:
            rows = [k for k in range(1, len(t)) if lo < t[k] <= lo + every + 1e-12]
            a, b = rows[0] - 1, rows[-1]
            du = (u[b] - u[a]) / (t[b] - t[a])
            mean = sum(drag[k] for k in rows) / len(rows)
            out.append((lo, mean / (rho * added_area(length, height) * du) - 1,
                        mean / (rho * added_area(extent, height) * du) - 1))
            lo += every
        print(f'{d}: L = {length} m, N ds = {extent:.5g} m ({n} particles)')
        print('  from [s]   SPH/ref - 1 (L)   (N ds)')
        for lo, e, ee in out:
            print(f'  {lo:8.4f}   {100 * e:+8.1f} %   {100 * ee:+8.1f} %')


if __name__ == '__main__':
    main(sys.argv[1:])
