"""The paper's experiments on the laboratory's scenes (fracsph.scenes), each a command:

    fracsph experiment fracture-intersection --out DIR            # the main job's run
    fracsph experiment fracture-intersection --out DIR --quick    # a tiny version (CI)
    fracsph experiment fracture-intersection --out DIR --flow-rate all --ensemble 5   # Figs. 6-8
    fracsph experiment flow-modes --out DIR                       # droplets to rivulet against Q (Fig. 5)
    fracsph experiment fifteen-inlets --out DIR                   # point-wise against diffuse inlets (Fig. 4)

Each writes DIR/NAME.json (its runs with parameters, seed, dx, wall time and results; `pass`;
the core build) and PNGs beside it.
"""
from . import flow_modes, fracture_intersection

EXPERIMENTS = {"fracture-intersection": fracture_intersection.run, "flow-modes": flow_modes.run,
               "fifteen-inlets": fracture_intersection.fifteen_inlets}
#: Each experiment's flow rates [mL/min] for `--flow-rate all`.
EXPERIMENT_FLOW_RATES = {"fracture-intersection": fracture_intersection.FLOW_RATES,
                         "flow-modes": flow_modes.FLOW_RATES, "fifteen-inlets": ()}
