"""A drop of water sliding down an inclined PMMA-like plate, with the shipped calibration.

    python examples/drop_on_inclined_plate.py [--quick] [--angle DEG] [--volume ML] [--out DIR]

The plate is periodic along the slope, so the drop can slide as far as it likes; gravity is
tilted by the inclination. Prints the drop's mean speed down the slope and the Mach number of its
fastest particle (the run-time watch) as it goes, and writes frames for ParaView.
"""
import argparse
import math

import fracsph
from fracsph import Domain, Output, Physics, Simulation, geometry


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.05 s of sliding")
    ap.add_argument("--angle", type=float, default=60.0, help="inclination from the horizontal [deg]")
    ap.add_argument("--volume", type=float, default=0.05, help="drop volume [mL]")
    ap.add_argument("--out", default="drop-out")
    args = ap.parse_args()
    dx, g, a = 5e-4, 9.81, math.radians(args.angle)
    water = {**fracsph.calibrated("water-pmma", dx=dx), "body_force": (g * math.sin(a), 0.0, -g * math.cos(a))}
    sim = Simulation(physics=Physics(**water),
                     domain=Domain(lower=(0, -0.008, -3 * dx), upper=(0.04, 0.008, 0.01), periodic=(True, True, False)),
                     output=Output(directory=args.out, every_time=0.01))
    sim.add_wall_plate(axis=2, at=0.0, facing=1)
    points, _, _ = geometry.lattice_cap(args.volume * 1e-6, 65.0, dx)
    points[:, 0] += 0.01
    sim.add_fluid_points(points)

    def report(s):
        print(f"t = {s.time:.3f} s: mean speed down the slope {s.fluid.velocity[:, 0].mean():.3f} m/s, "
              f"Mach {s.engine.mach:.2f}")

    sim.run(t_end=0.05 if args.quick else 0.5, callback=report, every=200)


if __name__ == "__main__":
    main()
