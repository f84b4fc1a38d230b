"""The paper's experiments on the laboratory's scenes (fracsph.scenes), each a command:

    fracsph experiment fracture-intersection --out DIR            # the main job's run
    fracsph experiment fracture-intersection --out DIR --quick    # a tiny version (CI)
    fracsph experiment flow-modes --out DIR                       # droplets to rivulet against Q (Fig. 5)

Each writes DIR/NAME.json (its runs with parameters, seed, dx, wall time and results; `pass`;
the core build) and PNGs beside it.
"""
from . import flow_modes, fracture_intersection

EXPERIMENTS = {"fracture-intersection": fracture_intersection.run, "flow-modes": flow_modes.run}
