"""fibersph's reference workload written for PySPH 1.0b2, for a side-by-side speed comparison.

The workload of `fibersph bench`: the paper's channel, 0.4 m x 0.09 m at dx = 1 mm (400 x 90 =
36,000 fluid particles), h = dx, the cubic spline, rho0 = 1000 kg/m^3, mu = 0.004 Pa s,
c = 100 m/s with P = c^2 (rho - rho0), Morris' viscosity, g_x = 1 m/s^2, dt = 1e-6 s, periodic
in x. PySPH has no mirror walls, so the walls are 3 rows of fixed particles on each side whose
density follows the continuity equation from the fluid (as in fibersph's `walls.model =
"particles"` before the Adami extrapolation); Eq. (13) is not in PySPH and is left out. One
force evaluation per step (PySPH's predictor-corrector evaluates once per step).

    OMP_NUM_THREADS=1 python pysph_channel.py --openmp --disable-output --max-steps 2000 -d OUT

PySPH prints "Run took: T secs"; docs/scripts/peers/run_pysph.sh turns it into particle updates
per second.
"""
import numpy as np

from pysph.base.kernels import CubicSpline
from pysph.base.nnps import DomainManager
from pysph.base.utils import get_particle_array
from pysph.solver.application import Application
from pysph.solver.solver import Solver
from pysph.sph.basic_equations import ContinuityEquation, IsothermalEOS
from pysph.sph.equation import Equation, Group
from pysph.sph.integrator import PECIntegrator
from pysph.sph.integrator_step import IntegratorStep, WCSPHStep
from pysph.sph.wc.basic import MomentumEquation
from pysph.sph.wc.viscosity import LaminarViscosity

LENGTH, HEIGHT, DX = 0.4, 0.09, 1e-3
RHO0, MU, C, GX = 1000.0, 0.004, 100.0, 1.0
WALL_ROWS, DT = 3, 1e-6


class Velocity(Equation):
    """The position rate is the velocity (no XSPH)."""

    def initialize(self, d_idx, d_ax, d_ay, d_az, d_u, d_v, d_w):
        d_ax[d_idx] = d_u[d_idx]
        d_ay[d_idx] = d_v[d_idx]
        d_az[d_idx] = d_w[d_idx]


class FixedWallStep(IntegratorStep):
    """Wall particles do not move; their density is integrated from the continuity rate."""

    def initialize(self, d_idx, d_rho0, d_rho):
        d_rho0[d_idx] = d_rho[d_idx]

    def stage1(self, d_idx, d_rho0, d_rho, d_arho, dt):
        d_rho[d_idx] = d_rho0[d_idx] + 0.5 * dt * d_arho[d_idx]

    def stage2(self, d_idx, d_rho0, d_rho, d_arho, dt):
        d_rho[d_idx] = d_rho0[d_idx] + dt * d_arho[d_idx]


class Channel(Application):
    def create_domain(self):
        return DomainManager(xmin=0.0, xmax=LENGTH, periodic_in_x=True)

    def create_particles(self):
        nx, ny = int(round(LENGTH / DX)), int(round(HEIGHT / DX))
        xs = (np.arange(nx) + 0.5) * DX
        gx, gy = np.meshgrid(xs, (np.arange(ny) + 0.5) * DX)
        rows = (np.arange(WALL_ROWS) + 0.5) * DX
        wy = np.concatenate([-rows, HEIGHT + rows])
        wx, wy = np.meshgrid(xs, wy)
        mass = RHO0 * DX * DX
        arrays = []
        for name, x, y in (("fluid", gx, gy), ("wall", wx, wy)):
            x, y = x.ravel(), y.ravel()
            pa = get_particle_array(
                name=name, x=x, y=y, m=np.full_like(x, mass), rho=np.full_like(x, RHO0),
                h=np.full_like(x, DX),
            )
            # What the equations and the integrator steps read and write.
            for prop in ("rho0", "arho", "cs", "dt_cfl", "dt_force", "x0", "y0", "z0", "u0",
                         "v0", "w0", "ax", "ay", "az", "au", "av", "aw"):
                if prop not in pa.properties:
                    pa.add_property(prop)
            pa.cs[:] = C
            arrays.append(pa)
        return arrays

    def create_solver(self):
        integrator = PECIntegrator(fluid=WCSPHStep(), wall=FixedWallStep())
        return Solver(
            kernel=CubicSpline(dim=2), dim=2, integrator=integrator, dt=DT, tf=1.0,
            adaptive_timestep=False,
        )

    def create_equations(self):
        return [
            Group(equations=[
                IsothermalEOS(dest="fluid", sources=None, rho0=RHO0, c0=C, p0=0.0),
                IsothermalEOS(dest="wall", sources=None, rho0=RHO0, c0=C, p0=0.0),
            ]),
            Group(equations=[
                ContinuityEquation(dest="fluid", sources=["fluid", "wall"]),
                ContinuityEquation(dest="wall", sources=["fluid"]),
                MomentumEquation(dest="fluid", sources=["fluid", "wall"], c0=C, alpha=0.0,
                                 beta=0.0, gx=GX),
                LaminarViscosity(dest="fluid", sources=["fluid", "wall"], nu=MU / RHO0),
                Velocity(dest="fluid", sources=None),
            ]),
        ]


if __name__ == "__main__":
    Channel().run()
