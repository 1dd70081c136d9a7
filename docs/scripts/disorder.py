#!/usr/bin/env python3
"""The fluid's disorder in one snapshot (docs/fluid-fidelity.md, "Remedies aimed at the cavities").

Usage: disorder.py SNAPSHOT.vtp DX [LENGTH]

SNAPSHOT.vtp: a fluid snapshot of a run (RUN_DIR/vtk/fluid_NNNNNN.vtp); DX the case's particle
spacing [m]; LENGTH the period in x [m] (default 0.4, the paper's channel). Prints the pressure's
percentiles, the share of particles below zero pressure, each particle's nearest-neighbour
distance as percentiles in units of DX, the number of particles with a neighbour nearer than
0.5 DX (paired), the number of empty 3 DX x 3 DX boxes inside the fluid (cavities: boxes that
should hold 9 particles and hold none, away from the walls), and the closest pairs. Standard
library only."""
import base64, math, re, struct, sys


def read_vtp(path):
    """The point arrays of a binary VTK PolyData file (UInt64 headers) by name."""
    text = open(path).read()
    kinds = {'Float64': ('d', 8), 'UInt32': ('I', 4), 'UInt8': ('B', 1)}
    out = {}
    pattern = r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d+)" format="binary">\s*([^<]*)</DataArray>'
    for typ, name, nc, data in re.findall(pattern, text):
        raw = base64.b64decode(data.strip())
        n = struct.unpack('<Q', raw[:8])[0]
        code, size = kinds[typ]
        values = struct.unpack('<%d%s' % (n // size, code), raw[8:8 + n])
        nc = int(nc)
        out[name] = [values[i:i + nc] for i in range(0, len(values), nc)] if nc > 1 else list(values)
    return out


def percentile(sorted_values, q):
    return sorted_values[min(len(sorted_values) - 1, int(q / 100.0 * len(sorted_values)))]


def main():
    path, dx = sys.argv[1], float(sys.argv[2])
    length = float(sys.argv[3]) if len(sys.argv) > 3 else 0.4
    d = read_vtp(path)
    fluid = [i for i, k in enumerate(d['kind']) if k == 0]
    x = [d['Points'][i][0] for i in fluid]
    y = [d['Points'][i][1] for i in fluid]
    p = [d['pressure'][i] for i in fluid]
    n = len(fluid)
    ps = sorted(p)
    print('fluid particles', n)
    print('pressure [Pa] at 0.1 / 1 / 5 / 50 / 95 / 99 / 99.9 %:',
          ' / '.join('%.3g' % percentile(ps, q) for q in (0.1, 1, 5, 50, 95, 99, 99.9)))
    print('share below zero pressure %.3f' % (sum(v < 0 for v in p) / n))
    cells = {}
    for i in range(n):
        cells.setdefault((int(x[i] // dx), int(y[i] // dx)), []).append(i)
    nx = int(round(length / dx))
    nearest = [math.inf] * n
    partner = [-1] * n
    for (cx, cy), members in cells.items():
        near = [j for ox in (-1, 0, 1) for oy in (-1, 0, 1)
                for j in cells.get(((cx + ox) % nx, cy + oy), [])]
        for i in members:
            for j in near:
                if j == i:
                    continue
                ddx = x[i] - x[j]
                ddx -= length * round(ddx / length)
                r = math.hypot(ddx, y[i] - y[j])
                if r < nearest[i]:
                    nearest[i], partner[i] = r, j
    ns = sorted(nearest)
    print('nearest neighbour / dx at 0.01 / 0.1 / 1 / 5 / 50 %:',
          ' / '.join('%.3f' % (percentile(ns, q) / dx) for q in (0.01, 0.1, 1, 5, 50)))
    paired = [i for i in range(n) if nearest[i] < 0.5 * dx]
    print('paired (a neighbour within 0.5 dx): %d, of them below zero pressure: %d'
          % (len(paired), sum(p[i] < 0 for i in paired)))
    height = max(y) + 0.5 * dx
    box = 3 * dx
    counts = {}
    for i in range(n):
        counts[(int(x[i] // box), int(y[i] // box))] = counts.get((int(x[i] // box), int(y[i] // box)), 0) + 1
    empty = [(bx, by) for bx in range(int(length / box)) for by in range(1, int(height / box) - 1)
             if counts.get((bx, by), 0) == 0]
    print('empty 3dx boxes away from the walls (cavities): %d' % len(empty))
    for bx, by in empty[:10]:
        print('  cavity at x = %.4f, y = %.4f m' % ((bx + 0.5) * box, (by + 0.5) * box))
    print('closest pairs: x [m], y [m], r/dx, p [Pa]')
    for i in sorted(range(n), key=lambda i: nearest[i])[:6:2]:
        print('  %.4f %.4f %.3f %.3g / %.3g' % (x[i], y[i], nearest[i] / dx, p[i], p[partner[i]]))


if __name__ == '__main__':
    main()
