#!/usr/bin/env python3
"""The paper's start-up channel on an ordered lattice: the floor of the mirror-wall discretisation.

Rows of particles at y = (k + 1/2) dx that keep their order and only slide along x see each
other through the Morris viscous term as a three-point Laplacian (its lattice sum at h = dx is
1.003 of nu), and the mirror wall as a ghost row at -dx/2 with the velocity -u_0. This integrates
that semi-discrete system, u_k' = g(t) + nu (u_{k-1} - 2 u_k + u_{k+1}) / dx^2, for the paper's
channel (H = 0.09 m, nu = 4e-6 m^2/s, Eq. 2 ramp) and prints the wall force (both walls,
L = 0.4 m) against the exact start-up solution of `fibersph validate channel`. What it shows is
the best a scheme with this wall can do at a spacing: any excess over it is the particles'
disorder or locking, not the resolution. The finest spacing checks the script itself.

    python3 docs/scripts/lattice_channel.py
"""
import math

EXACT = {0.3: 1.384, 0.5: 2.298, 0.75: 3.596, 1.0: 5.055, 1.5: 8.402}  # N/m, validate channel


def g(t):
    return 0.8 + 3.0 * t if t <= 3.0 else 9.8


def wall_force(dx, height=0.09, length=0.4, nu=4e-6, mu=4e-3):
    n = int(round(height / dx))
    u = [0.0] * n
    dt = 0.2 * dx * dx / nu
    t, out = 0.0, {}
    marks = sorted(EXACT)
    while len(out) < len(marks):
        gg = g(t + 0.5 * dt)
        lap = [
            ((u[k - 1] if k > 0 else -u[0]) - 2.0 * u[k] + (u[k + 1] if k < n - 1 else -u[-1]))
            / dx**2
            for k in range(n)
        ]
        for k in range(n):
            u[k] += dt * (gg + nu * lap[k])
        t += dt
        for m in marks:
            if m not in out and t >= m - 1e-12:
                out[m] = length * mu * (2.0 * u[0] / dx + 2.0 * u[-1] / dx)
    return out


if __name__ == "__main__":
    print("wall force of the ordered lattice against the exact solution, t = "
          + " / ".join(f"{m}" for m in sorted(EXACT)) + " s")
    for dx in (2e-3, 1e-3, 0.5e-3, 0.25e-3):
        f = wall_force(dx)
        print(f"dx = {dx * 1e3:.2f} mm: "
              + " / ".join(f"{100 * (f[m] / EXACT[m] - 1):+.1f} %" for m in sorted(EXACT)))
