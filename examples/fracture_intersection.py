"""Water from a tube down a block's face and across a horizontal fracture onto the digital
scale: the laboratory's scene (Kordilla, Noffz & Tartakovsky 2016, Figs. 1, 6-8).

    python examples/fracture_intersection.py [--quick] [--flow-rate ML_MIN] [--out DIR]

Prints what reached the scale and the flow mode of the last state; `fracsph experiment
fracture-intersection` is the full experiment with its report and pictures.
"""
import argparse

import fracsph
from fracsph import flowmodes, scenes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 1 cm block for 0.3 s")
    ap.add_argument("--flow-rate", type=float, default=2.0, help="mL/min")
    ap.add_argument("--out", default="fracture-out")
    args = ap.parse_args()
    size = dict(upper_height=0.01, lower_height=0.005, width=0.01, fracture_depth=0.005) if args.quick else {}
    sim, info = scenes.fracture_intersection(flow_rate_ml_min=args.flow_rate, **size,
                                             output=fracsph.Output(directory=args.out, every_time=0.05,
                                                                   scale_every=0.05))
    sim.run(t_end=0.3 if args.quick else 3.0)
    inlet = sim.inlets[0]
    mode = flowmodes.classify(sim.fluid.position, dx=sim.dx, inlet_height=info.inlet_center[2],
                              rivulet_length=0.5 * (info.inlet_center[2] - (info.fracture_roof_z or 0.0)))
    print(f"t = {sim.time:.2f} s: injected {1e6 * inlet['injected_mass_kg']:.1f} mg, on the scale "
          f"{1e6 * sim.outflow['z-']['mass_kg']:.1f} mg, first arrival {flowmodes.first_arrival(sim.scale)}, "
          f"mode {mode.mode}, {mode.trails} trail(s); the scale is in {args.out}/scale.csv")


if __name__ == "__main__":
    main()
