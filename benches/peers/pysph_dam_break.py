"""Times PySPH's WCSPH on its shipped 3D dam break (SPHERIC test 2), for issue 8.

PySPH's `pysph.examples.dam_break_3d` unchanged except for two things: the obstacle is
left out (our fixed ghosts have no 3D mesh walls, so our side cannot place it; it is 1,512
of 143,051 particles), and a post-step hook records the wall clock. The scene: a tank
3.22 x 1.0 x 1.0 m (z up, open top, one layer of boundary particles), a water column
1.228 x 1.0 x 0.55 m, spacing --dx (default the example's 0.02 m), Wendland C2 ("quintic"
in PySPH's naming) with h = 1.3 dx, Tait EOS with c0 = 10 sqrt(2 g H), artificial
viscosity alpha = 0.25, the EPEC predictor-corrector (two rate evaluations per step),
adaptive step, output off (`--disable-output`), OpenMP with OMP_NUM_THREADS threads.

The first --warmup steps (the Cython build is cached after the first run; the first step
also sizes PySPH's neighbour arrays) are not timed; the next --steps are. Prints one JSON
line: particles, steps, wall seconds, simulated seconds, ns per fluid particle-step.

Run by `benches/peers/run`:
    OMP_NUM_THREADS=2 python pysph_dam_break.py --steps 50
"""

import argparse
import json
import os
import sys
import tempfile
import time

from pysph.examples import dam_break_3d
from pysph.examples._db_geometry import DamBreak3DGeometry
from pysph.sph.scheme import WCSPHScheme


class Timed(dam_break_3d.DamBreak3D):
    """The example without its obstacle, with a clock on every step."""

    def initialize(self):
        super().initialize()
        self.stamps = []

    def consume_user_options(self):
        super().consume_user_options()
        self.geom = DamBreak3DGeometry(
            dx=self.dx,
            nboundary_layers=dam_break_3d.nboundary_layers,
            hdx=self.hdx,
            rho0=dam_break_3d.ro,
            with_obstacle=False,
        )

    def create_scheme(self):
        d = dam_break_3d
        return WCSPHScheme(
            ["fluid"], ["boundary"], dim=d.dim, rho0=d.ro, c0=d.c0, h0=d.h0,
            hdx=d.hdx, gz=-9.81, alpha=d.alpha, beta=d.beta, gamma=d.gamma,
            hg_correction=True, tensile_correction=False,
        )

    def post_step(self, solver):
        self.stamps.append((time.perf_counter(), solver.t))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--dx", type=float, default=0.02)
    args = parser.parse_args()
    out = tempfile.mkdtemp(prefix="pysph-")
    app = Timed(fname="dam_break_3d_timed")
    app.run([
        "--openmp", "--disable-output", "--dx", str(args.dx),
        "--max-steps", str(args.warmup + args.steps), "-d", out, "-q",
    ])
    fluid = app.particles[0].get_number_of_particles()
    walls = sum(p.get_number_of_particles() for p in app.particles[1:])
    (t0, s0), (t1, s1) = app.stamps[args.warmup - 1], app.stamps[-1]
    steps = len(app.stamps) - args.warmup
    wall = t1 - t0
    print(json.dumps({
        "code": "PySPH 1.0b2",
        "method": "WCSPH",
        "fluid": fluid,
        "walls": walls,
        "steps": steps,
        "threads": int(os.environ.get("OMP_NUM_THREADS", "0")),
        "wall_s": wall,
        "simulated_s": s1 - s0,
        "ns_per_particle_step": wall / (steps * fluid) * 1e9,
        "wall_s_per_simulated_s": wall / (s1 - s0),
    }))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
