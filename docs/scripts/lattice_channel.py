#!/usr/bin/env python3
"""The paper's start-up channel on an ordered lattice: the floor of a mirror-wall discretisation.

Rows of particles at y = (k + 1/2) dx that keep their order and only slide along x see each
other through the Morris viscous term as a three-point Laplacian (its lattice sum at h = dx is
1.003 of nu), and a mirror wall as a ghost row at -dx/2. Two ghost velocities:

* "mirror" (the paper's): -u_0;
* "balance" (`walls.image_velocity = "balance"`): -u_0 - g (dx/2)^2 / nu, the profile continued
  through the wall with the wall's momentum balance nu u_yy(0) = -g (u = 0 on the wall at all
  times, so its momentum equation is 0 = g + nu u_yy).

This integrates that semi-discrete system, u_k' = g(t) + nu (u_{k-1} - 2 u_k + u_{k+1}) / dx^2
(explicit, dt well below the diffusive limit and at most 20 us, so that the result is the
spacing's, not the time step's), for the paper's channel (H = 0.09 m, nu = 4e-6 m^2/s, Eq. 2
ramp) and prints the wall force (both walls, L = 0.4 m, (u_0 - u_ghost)/dx each) against the
exact start-up solution of `fibersph validate channel`. What it shows is the best a scheme with
that wall can do at a spacing: any excess over it is the particles' disorder or locking, not
the resolution. The finest spacing checks the script itself.

    python3 docs/scripts/lattice_channel.py
"""

EXACT = {0.3: 1.384, 0.5: 2.298, 0.75: 3.596, 1.0: 5.055, 1.5: 8.402}  # N/m, validate channel


def g(t):
    return 0.8 + 3.0 * t if t <= 3.0 else 9.8


def wall_force(dx, ghost, height=0.09, length=0.4, nu=4e-6, mu=4e-3):
    n = int(round(height / dx))
    u = [0.0] * n
    dt = min(0.1 * dx * dx / nu, 2e-5)
    t, out = 0.0, {}
    marks = sorted(EXACT)
    while len(out) < len(marks):
        gg = g(t + 0.5 * dt)
        lo, hi = ghost(u[0], gg, dx, nu), ghost(u[-1], gg, dx, nu)
        lap = [
            ((u[k - 1] if k > 0 else lo) - 2.0 * u[k] + (u[k + 1] if k < n - 1 else hi)) / dx**2
            for k in range(n)
        ]
        for k in range(n):
            u[k] += dt * (gg + nu * lap[k])
        t += dt
        for m in marks:
            if m not in out and t >= m - 1e-12:
                out[m] = length * mu * ((u[0] - lo) / dx + (u[-1] - hi) / dx)
    return out


GHOSTS = {
    "mirror": lambda u0, g, dx, nu: -u0,
    "balance": lambda u0, g, dx, nu: -u0 - g * (0.5 * dx) ** 2 / nu,
}

if __name__ == "__main__":
    print("wall force of the ordered lattice against the exact solution, t = "
          + " / ".join(f"{m}" for m in sorted(EXACT)) + " s")
    for name, ghost in GHOSTS.items():
        for dx in (2e-3, 1e-3, 0.5e-3):
            f = wall_force(dx, ghost)
            print(f"{name:8s} dx = {dx * 1e3:.2f} mm: "
                  + " / ".join(f"{100 * (f[m] / EXACT[m] - 1):+.1f} %" for m in sorted(EXACT)))
