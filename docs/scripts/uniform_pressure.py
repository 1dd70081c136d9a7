#!/usr/bin/env python3
"""What the fiber's pressure drag is made of, in one snapshot (docs/fluid-fidelity.md, "The fiber
particles' own pressure").

Usage: uniform_pressure.py RUN_DIR/vtk/fluid_NNNNNN.vtp RUN_DIR/vtk/fiber_NNNNNN.vtp DX [LENGTH]
       uniform_pressure.py RUN_DIR DX [LENGTH] [T_FROM]

The second form goes through every snapshot of RUN_DIR/vtk/fluid.pvd and fiber.pvd from
T_FROM [s] on (default 0) and prints one row per snapshot, then the means over them: how S and
the share S_x p of the drag go over the shedding.

DX the particle spacing [m] (h = DX, the cubic spline of Eq. 5, every particle of mass
rho0 DX^2 with rho0 = 1000 kg/m^3); LENGTH the period in x [m] (default 0.4, the paper's).

Sums the pressure part of Eq. (12) over the fiber-fluid pairs as the code does,
F = -sum m_a m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab [N/m] (a a fiber particle, b a fluid
particle), and splits it into the part of the fiber particles' own pressures p_a and the part of
the fluid's p_b. Beside it S = -sum m_a m_b (1/rho_a^2 + 1/rho_b^2) grad_a W_ab [N/m per Pa = m]:
the force that a uniform pressure of 1 Pa added to every particle would make (zero in a
continuum; in SPH the unevenness of the fiber's neighbourhood). Prints the fiber particles' mean
pressure beside the mean over them of the kernel-weighted (Shepard) mean pressure of the fluid
around each, the fluid's median pressure, and F again with each p_a replaced by that Shepard
mean. Standard library only."""
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from disorder import read_vtp  # noqa: E402


def analyse(fluid_path, fiber_path, dx, length):
    """One snapshot's figures (the module docs), as a dict."""
    rho0, h = 1000.0, dx
    mass = rho0 * dx * dx
    alpha = 10.0 / (7.0 * math.pi * h * h)
    fl, fb = read_vtp(fluid_path), read_vtp(fiber_path)
    pts = [(fl['Points'][i][0], fl['Points'][i][1], fl['pressure'][i], fl['density'][i])
           for i, k in enumerate(fl['kind']) if k == 0]
    cell = 2.0 * h
    grid = {}
    for q in pts:
        grid.setdefault((int(math.floor(q[0] / cell)), int(math.floor(q[1] / cell))), []).append(q)
    nx = int(round(length / cell))
    own, flu, shep, unit = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    p_fiber, p_around = [], []
    for q, pa, ra in zip(fb['Points'], fb['pressure'], fb['density']):
        xa, ya = q[0], q[1]
        cx, cy = int(math.floor(xa / cell)), int(math.floor(ya / cell))
        near = []
        for i in (-1, 0, 1):
            for j in (-1, 0, 1):
                for xb, yb, pb, rb in grid.get(((cx + i) % nx, cy + j), ()):
                    ddx = xa - xb
                    ddx -= length * round(ddx / length)
                    ddy = ya - yb
                    r = math.hypot(ddx, ddy)
                    s = r / h
                    if s >= 2.0 or r == 0.0:
                        continue
                    w = alpha * ((1.0 - 1.5 * s * s + 0.75 * s ** 3) if s < 1.0 else 0.25 * (2.0 - s) ** 3)
                    dw = alpha / h * ((-3.0 * s + 2.25 * s * s) if s < 1.0 else -0.75 * (2.0 - s) ** 2)
                    near.append((dw / r * ddx, dw / r * ddy, w, pb, rb))  # grad_a W_ab, W_ab
        if not near:
            continue
        p_sh = sum(n[2] * n[3] for n in near) / sum(n[2] for n in near)
        p_fiber.append(pa)
        p_around.append(p_sh)
        for gx, gy, _, pb, rb in near:
            for k, g in ((0, gx), (1, gy)):
                own[k] -= mass * mass * pa / ra ** 2 * g
                flu[k] -= mass * mass * pb / rb ** 2 * g
                shep[k] -= mass * mass * p_sh / rho0 ** 2 * g
                unit[k] -= mass * mass * (1.0 / ra ** 2 + 1.0 / rb ** 2) * g
    pressures = sorted(q[2] for q in pts)
    mean = lambda v: sum(v) / len(v)
    return {'p_med': pressures[len(pressures) // 2], 'p_mean': mean(pressures),
            'p_fiber': mean(p_fiber), 'p_fiber_min': min(p_fiber), 'p_around': mean(p_around),
            'own': own, 'fluid': flu, 'shepard_x': shep[0] + flu[0], 'S': unit}


def snapshots(run_dir, name):
    """(time, path) of each snapshot listed in RUN_DIR/vtk/NAME.pvd."""
    vtk = os.path.join(run_dir, 'vtk')
    text = open(os.path.join(vtk, name + '.pvd')).read()
    found = re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', text)
    return [(float(t), os.path.join(vtk, f)) for t, f in found]


def one(fluid_path, fiber_path, dx, length):
    r = analyse(fluid_path, fiber_path, dx, length)
    own, flu, unit, p_med = r['own'], r['fluid'], r['S'], r['p_med']
    print(f'fluid median pressure {p_med:.0f} Pa; fiber particles: mean pressure {r["p_fiber"]:.0f} Pa '
          f'(min {r["p_fiber_min"]:.0f}), the fluid around them {r["p_around"]:.0f} Pa')
    print(f'pressure force on the fiber F = ({own[0] + flu[0]:.3f}, {own[1] + flu[1]:.3f}) N/m: '
          f'its own pressures\' part {own[0]:.3f}, the fluid\'s {flu[0]:.3f} (x)')
    print(f'with each p_a the fluid\'s around it: F_x = {r["shepard_x"]:.3f} N/m')
    print(f'per Pa of uniform pressure S = ({unit[0]:.4e}, {unit[1]:.4e}) m; S_x p_med = {unit[0] * p_med:.3f} N/m')


def series(run_dir, dx, length, t_from):
    fluid = [s for s in snapshots(run_dir, 'fluid') if s[0] >= t_from]
    fiber = dict(snapshots(run_dir, 'fiber'))
    cols = ('t [s]', 'p_med [Pa]', 'p_mean [Pa]', 'p_fiber [Pa]', 'p_around [Pa]', 'F_x [N/m]',
            'own_x [N/m]', 'fluid_x [N/m]', 'S_x [mm]', 'S_x p_mean [N/m]', 'S_x p_med [N/m]')
    print(' '.join(f'{c:>16}' for c in cols))
    rows = []
    for t, path in fluid:
        if t not in fiber:
            continue
        r = analyse(path, fiber[t], dx, length)
        sx = r['S'][0]
        row = (t, r['p_med'], r['p_mean'], r['p_fiber'], r['p_around'], r['own'][0] + r['fluid'][0],
               r['own'][0], r['fluid'][0], sx * 1e3, sx * r['p_mean'], sx * r['p_med'])
        rows.append(row)
        print(' '.join(f'{v:16.4f}' for v in row), flush=True)
    if rows:
        means = [sum(r[k] for r in rows) / len(rows) for k in range(len(cols))]
        print(f'mean over {len(rows)} snapshots, t = {rows[0][0]:.4f} to {rows[-1][0]:.4f} s:')
        print(' '.join(f'{v:16.4f}' for v in means[1:]).rjust(17 * len(cols) - 1))


def main():
    if os.path.isdir(sys.argv[1]):
        dx = float(sys.argv[2])
        length = float(sys.argv[3]) if len(sys.argv) > 3 else 0.4
        t_from = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0
        series(sys.argv[1], dx, length, t_from)
    else:
        length = float(sys.argv[4]) if len(sys.argv) > 4 else 0.4
        one(sys.argv[1], sys.argv[2], float(sys.argv[3]), length)


if __name__ == '__main__':
    main()
