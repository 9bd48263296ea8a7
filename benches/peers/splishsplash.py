"""Times SPlisHSPlasH (the `pysplishsplash` wheel) on the 3D dam break of issue 8.

The scene: a water column 0.5 x 1.0 x 0.5 m (x, y up, z) in a closed box 1.6 x 1.0 x 0.67 m,
particle spacing 2 r = 0.0125 m, Akinci et al. (2012) wall particles, output off. The
column is inset by one spacing from the walls, as SPlisHSPlasH's own scenes do. The
first `--warmup` steps (the boundary sampling has happened in `init`) are not timed; then
`--steps` steps are, and the script prints one JSON line: method, particles, steps,
threads, wall seconds, simulated seconds and ns per fluid particle-step.

With `--search N` it times SPlisHSPlasH's neighbour search alone (CompactNSearch,
`Simulation.performNeighborhoodSearch`, every point set it searches) N times at the end of
the run, and `--dump FILE` writes the points it searched (fluid, then wall particles) as
little-endian f64 x, y, z after two u64 counts, for our finder to time on the same points.

Run by `benches/peers/run` (which sets LD_PRELOAD, see there):
    python splishsplash.py --method iisph --steps 50
"""

import argparse
import json
import os
import struct
import sys
import tempfile
import time

import pysplishsplash as sph

METHODS = {"wcsph": 0, "pcisph": 1, "iisph": 3, "dfsph": 4}


def scene(method: str, spacing: float, max_error: float) -> dict:
    r = 0.5 * spacing
    box = [1.6, 1.0, 0.67]
    solver = {
        "minIterations": 2,
        "maxIterations": 100,
        "maxError": max_error,
    }
    config = {
        "particleRadius": r,
        "simulationMethod": METHODS[method],
        "gravitation": [0.0, -9.81, 0.0],
        "timeStepSize": 0.001,
        "cflMethod": 1,
        "cflFactor": 0.5 if method == "wcsph" else 1.0,
        "cflMaxTimeStepSize": 0.005,
        "boundaryHandlingMethod": 0,
        "enableZSort": True,
        "numberOfStepsPerRenderUpdate": 1,
        "enablePartioExport": False,
        "enableVTKExport": False,
        "dataExportFPS": 0.0,
    }
    key = {"wcsph": "WCSPH", "pcisph": "PCISPH", "iisph": "IISPH", "dfsph": "DFSPH"}[method]
    if method == "dfsph":
        solver.update({"maxIterationsV": 100, "maxErrorV": 0.1, "enableDivergenceSolver": True})
    if method == "wcsph":
        config["WCSPH"] = {"stiffness": 50000.0, "exponent": 7.0}
    else:
        config[key] = solver
    # The wheel installs its data next to the environment's executables.
    box_obj = os.path.join(sys.prefix, "bin", "data", "models", "UnitBox.obj")
    return {
        "Configuration": config,
        "Materials": [{"id": "Fluid", "density0": 1000.0, "viscosityMethod": 0}],
        "RigidBodies": [
            {
                "geometryFile": os.path.abspath(box_obj),
                "translation": [0.5 * box[0], 0.5 * box[1], 0.5 * box[2]],
                "rotationAxis": [1, 0, 0],
                "rotationAngle": 0,
                "scale": box,
                "isDynamic": False,
                "isWall": True,
                "mapInvert": True,
                "mapThickness": 0.0,
                "mapResolution": [40, 25, 17],
            }
        ],
        "FluidBlocks": [
            {
                "denseMode": 0,
                "start": [spacing, spacing, spacing],
                "end": [0.5, 1.0, 0.5],
            }
        ],
    }


def dump(sim, path: str) -> None:
    """The fluid's and the walls' positions, for our finder (see the module doc)."""
    fluid = sim.getFluidModel(0)
    xs = [fluid.getPosition(i) for i in range(fluid.numActiveParticles())]
    walls = []
    for b in range(sim.numberOfBoundaryModels()):
        model = sim.getBoundaryModel(b)
        walls += [model.getPosition(i) for i in range(model.numberOfParticles())]
    with open(path, "wb") as f:
        f.write(struct.pack("<QQ", len(xs), len(walls)))
        for x in xs + walls:
            f.write(struct.pack("<ddd", x[0], x[1], x[2]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=sorted(METHODS), default="dfsph")
    parser.add_argument("--spacing", type=float, default=0.0125)
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--search", type=int, default=0, help="time N neighbour searches")
    parser.add_argument("--dump", help="write the searched points here")
    parser.add_argument("--max-error", type=float, default=0.01, help="pressure solve tolerance, percent of rho0 as SPlisHSPlasH counts it")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="splishsplash-")
    path = os.path.join(work, "scene.json")
    with open(path, "w") as f:
        json.dump(scene(args.method, args.spacing, args.max_error), f)
    base = sph.Exec.SimulatorBase()
    base.init(useGui=False, outputDir=work, sceneFile=path)
    base.setValueFloat(base.STOP_AT, 1e6)
    # SimulatorBase.run() owns the loop: the callback after each step takes the times and
    # ends the run after warmup + steps by moving STOP_AT to the current time.
    marks = []
    counts = {}
    iterations = []
    searches = []

    def after_step() -> None:
        clock = sph.TimeManager.getCurrent()
        marks.append((time.perf_counter(), clock.getTime()))
        # The pressure solve's iterations this step (and DFSPH's divergence solve's).
        step = sph.Simulation.getCurrent().getTimeStep()
        solves = [
            step.getValueInt(getattr(type(step), name))
            for name in ("SOLVER_ITERATIONS", "SOLVER_ITERATIONS_V")
            if hasattr(type(step), name)
        ]
        iterations.append(solves)
        if len(marks) == args.warmup + args.steps + 1:
            base.setValueFloat(base.STOP_AT, clock.getTime())
            # run() frees the simulation when it returns: count the particles now.
            sim = sph.Simulation.getCurrent()
            counts["fluid"] = sim.getFluidModel(0).numActiveParticles()
            counts["walls"] = sum(
                sim.getBoundaryModel(i).numberOfParticles()
                for i in range(sim.numberOfBoundaryModels())
            )
            for _ in range(args.search):
                start = time.perf_counter()
                sim.performNeighborhoodSearch()
                searches.append(time.perf_counter() - start)
            if args.dump:
                dump(sim, args.dump)

    base.setTimeStepCB(after_step)
    base.run()
    (start, t0), (end, t1) = marks[args.warmup], marks[args.warmup + args.steps]
    wall, simulated = end - start, t1 - t0
    n, walls = counts["fluid"], counts["walls"]
    timed = iterations[args.warmup + 1 : args.warmup + args.steps + 1]
    mean_iterations = [sum(c) / len(timed) for c in zip(*timed)] if timed and timed[0] else []
    if searches:
        points = n + walls
        # The median search: the first may still be sizing its arrays.
        median = sorted(searches)[len(searches) // 2]
        print(json.dumps({
            "code": "SPlisHSPlasH 2.19.0",
            "method": "neighbour search (CompactNSearch)",
            "fluid": n,
            "walls": walls,
            "searches": len(searches),
            "threads": int(os.environ.get("OMP_NUM_THREADS", os.cpu_count())),
            "median_s": median,
            "ns_per_point": 1e9 * median / points,
        }))
        return
    print(json.dumps({
        "code": "SPlisHSPlasH 2.19.0",
        "method": args.method.upper(),
        "fluid": n,
        "walls": walls,
        "steps": args.steps,
        "threads": int(os.environ.get("OMP_NUM_THREADS", os.cpu_count())),
        "wall_s": wall,
        "simulated_s": simulated,
        "ns_per_particle_step": 1e9 * wall / (n * args.steps),
        "wall_s_per_simulated_s": wall / simulated if simulated > 0 else None,
        "iterations_per_step": mean_iterations,
    }))


if __name__ == "__main__":
    main()
