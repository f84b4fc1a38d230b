"""Plane Poiseuille flow between two walls, against the analytic start-up solution.

    python examples/channel.py [--quick] [--out DIR]

Water-like fluid (mu = 1e-3 Pa s) in a channel L = 1 mm wide driven by a body force; periodic
along the flow. Prints the centre-line speed against the series solution and writes frames
(DIR/fracsph.xdmf for ParaView).
"""
import argparse
import math

import numpy as np

import fracsph


def poiseuille(y, t, L, nu, force, terms=50):
    """v_x(y, t) of the flow started from rest (Morris et al. 1997, eq. 21)."""
    v = force / (2 * nu) * y * (L - y)
    for k in range(terms):
        n = 2 * k + 1
        v -= 4 * force * L ** 2 / (nu * math.pi ** 3 * n ** 3) * np.sin(n * math.pi * y / L) * \
            np.exp(-(n * math.pi) ** 2 * nu * t / L ** 2)
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 particles across, 0.05 s")
    ap.add_argument("--out", default="channel-out")
    args = ap.parse_args()
    L, n = 1e-3, (10 if args.quick else 20)
    dx, mu, rho, force = L / n, 1e-3, 1000.0, 1e-4
    t_end = 0.05 if args.quick else 0.5
    sim = fracsph.Simulation(
        physics=fracsph.Physics(dx=dx, rho0=rho, c0=0.02, mu=mu, body_force=(force, 0, 0)),
        domain=fracsph.Domain(lower=(0, -4 * dx, 0), upper=(6 * dx, L + 4 * dx, 6 * dx), periodic=(True, False, True)),
        output=fracsph.Output(directory=args.out, every_time=t_end / 5))
    sim.add_fluid_block(lower=(0, 0, 0), upper=(6 * dx, L, 6 * dx))
    sim.add_wall_plate(axis="y", at=0.0, facing=+1)
    sim.add_wall_plate(axis="y", at=L, facing=-1)
    sim.run(t_end=t_end)
    y, v = sim.fluid.position[:, 1], sim.fluid.velocity[:, 0]
    exact = poiseuille(y, sim.time, L, mu / rho, force)
    err = np.abs(v - exact).max() / (force * L ** 2 / (8 * mu / rho))
    print(f"t = {sim.time:.3f} s, {sim.step} steps: centre-line speed {v.max() * 1e6:.2f} um/s "
          f"(analytic {exact.max() * 1e6:.2f}); max error {100 * err:.2f} % of the steady peak")


if __name__ == "__main__":
    main()
