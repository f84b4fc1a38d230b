"""The laboratory's scenes (fracsph.scenes): walls only where fluid can reach, each site once, the
fracture's back as asked, refusals by name, and water that enters and is weighed."""
import numpy as np
import pytest

import fracsph
from fracsph import scenes

DX = 5e-4


def _walls(sim):
    p = sim.particles()
    w = p["kind"] == 1
    return p["position"][w], p["normal"][w], p["depth"][w]


def test_the_fracture_scene_has_walls_only_behind_reachable_faces():
    sim, info = scenes.fracture_intersection(dx=DX, output=fracsph.Output(quiet=True))
    pos, normal, depth = _walls(sim)
    assert len(pos) == info.total_wall_particles
    # Each lattice site once (the faces' skins meet at the fracture's edges).
    assert len(np.unique(np.rint(pos / (0.01 * DX)).astype(np.int64), axis=0)) == len(pos)
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    block = pos[:, 0] > 0
    assert np.all(depth[block] > 0) and np.all(depth[block] < 3 * DX)
    # Nothing deeper in the blocks than three layers behind the front face, the fracture's floor
    # and roof, and the top: the interiors are empty.
    x, z = pos[block, 0], pos[block, 2]
    z_f, z_r = info.fracture_floor_z, info.fracture_roof_z
    top = z.max() + 0.5 * DX
    near_face = (x < 3 * DX) | ((z < z_f) & (z > z_f - 3 * DX)) | ((z > z_r) & (z < z_r + 3 * DX)) | (z > top - 3 * DX)
    assert np.all(near_face)
    # The fracture is open: no wall between its floor and roof.
    assert not np.any((z > z_f) & (z < z_r))
    # Normals: the front face's into -x, the floor's +z, the roof's -z (away from edges).
    mid = block & (pos[:, 2] > z_r + 6 * DX) & (pos[:, 2] < top - 6 * DX)
    assert np.allclose(normal[mid], [-1, 0, 0])
    floor = block & (pos[:, 0] > 6 * DX) & (pos[:, 2] < z_f)
    assert len(floor) and np.allclose(normal[floor], [0, 0, 1])
    roof = block & (pos[:, 0] > 6 * DX) & (pos[:, 2] > z_r) & (pos[:, 2] < z_r + 3 * DX)
    assert np.allclose(normal[roof], [0, 0, -1])
    assert info.fracture_back == "outflow" and sim.domain.get("outflow_upper")[0]


def test_a_taller_block_costs_its_face_only():
    _, five = scenes.fracture_intersection(dx=DX, upper_height=0.05, output=fracsph.Output(quiet=True))
    _, twenty = scenes.fracture_intersection(dx=DX, upper_height=0.20, output=fracsph.Output(quiet=True))
    # 15 cm more of front face, 2 cm wide, 3 layers: 300 x 40 x 3 sites.
    assert twenty.total_wall_particles - five.total_wall_particles == 300 * 40 * 3


def test_a_closed_fracture_back_and_a_spacer_are_walls():
    sim, info = scenes.fracture_intersection(dx=DX, fracture_back="closed", spacers=[(0.005, 0.01)],
                                             output=fracsph.Output(quiet=True))
    assert info.wall_particles["fracture back"] > 0 and info.wall_particles["spacer 0"] > 0
    assert not sim.domain.get("outflow_upper")[0]
    pos, normal, _ = _walls(sim)
    gap = (pos[:, 2] > info.fracture_floor_z) & (pos[:, 2] < info.fracture_roof_z) & (pos[:, 0] > 0)
    assert np.any(gap)   # the spacer and the back wall stand in the gap


@pytest.mark.parametrize("kwargs, key", [
    (dict(aperture=2.6e-3), "aperture"),
    (dict(upper_height=-0.05), "upper_height"),
    (dict(fracture_back="open"), "fracture_back"),
    (dict(inner_diameter=5e-4), "inner_diameter"),
    (dict(width=float("nan")), "width"),
    (dict(tubes=0), "tubes"),
    (dict(tubes=True), "tubes"),
    (dict(tubes=5), "tubes"),                       # 5 tubes of 4.5 mm do not fit in 2 cm
    (dict(inlet="diffuse", sponge_depth=0.02), "sponge_depth"),
    (dict(inlet="sponge"), "inlet"),
    (dict(inlet="diffuse", position_jitter=0.1), "position_jitter"),
    (dict(inlet="diffuse", sponge_depth=3e-4), "sponge_depth"),
])
def test_bad_scene_parameters_are_refused_by_name(kwargs, key):
    with pytest.raises(fracsph.CaseError) as err:
        scenes.fracture_intersection(dx=DX, output=fracsph.Output(quiet=True), **kwargs)
    assert err.value.key == key


def test_a_strip_of_tubes_and_the_sponge_deliver_the_same_total_flow():
    """tubes = 3: three tubes along the top edge, one in the middle of each third of the width,
    each at the flow rate; inlet = "diffuse": one area source against the face across the whole
    width at three times that rate, and no tube walls."""
    out = fracsph.Output(quiet=True)
    sim, info = scenes.fracture_intersection(dx=DX, tubes=3, flow_rate_ml_min=2.5, output=out)
    ins = sim.inlets
    assert [i["kind"] for i in ins] == ["tube"] * 3
    assert [c[1] for c in info.inlet_centers] == pytest.approx([(k + 0.5) * 0.02 / 3 for k in range(3)], abs=0.6 * DX)
    assert sum(i["flow_rate_ml_min"] for i in ins) == pytest.approx(7.5)
    assert sum(1 for k in info.wall_particles if k.startswith("tube ")) == 3
    sponge, s_info = scenes.fracture_intersection(dx=DX, tubes=3, flow_rate_ml_min=2.5, inlet="diffuse", output=out)
    (area,) = sponge.inlets
    assert area["kind"] == "area" and area["flow_rate_ml_min"] == pytest.approx(7.5)
    assert s_info.inlet == "diffuse" and not any(k.startswith("tube") for k in s_info.wall_particles)
    assert s_info.total_wall_particles == info.total_wall_particles - sum(
        v for k, v in info.wall_particles.items() if k.startswith("tube"))


def test_water_enters_the_fracture_scene_and_the_balance_closes(tmp_path):
    sim, info = scenes.fracture_intersection(dx=DX, upper_height=0.01, lower_height=0.005, width=0.01,
                                             output=fracsph.Output(directory=str(tmp_path), scale_every=0.02,
                                                                   quiet=True))
    sim.run(t_end=0.1)
    (row,) = sim.inlets
    assert row["emitted"] > 10 and row["blocked_steps"] == 0
    assert abs(sim.mass_balance_error) < 1e-6 * row["particle_mass_kg"]
    assert len(sim.scale["time_s"]) == 6
    # The emitted water is on the face side of the blocks, below the tube's mouth.
    x = sim.fluid.position[:, 0]
    assert np.all(x < 0)
    assert info.inlet_center[2] > sim.fluid.position[:, 2].min()


def test_the_vertical_plate_is_the_block_without_a_fracture():
    sim, info = scenes.vertical_plate(dx=DX, height=0.02, width=0.01, output=fracsph.Output(quiet=True))
    assert info.fracture_floor_z is None
    pos, normal, _ = _walls(sim)
    face = pos[:, 0] > 0
    top = pos[face, 2].max() + 0.5 * DX
    below_top = face & (pos[:, 2] < top - 3 * DX)
    assert pos[below_top, 0].max() < 3 * DX                       # the face's three layers
    assert pos[face, 0].max() < sim.domain.get("upper")[0]        # the top strip, to the box's back


def test_the_blocks_stand_on_a_hydrophobic_grill_whose_bars_carry_their_own_s_sf():
    grill = scenes.Grill()
    plain, plain_info = scenes.fracture_intersection(dx=DX, output=fracsph.Output(quiet=True))
    sim, info = scenes.fracture_intersection(dx=DX, output=fracsph.Output(quiet=True), grill=grill)
    lift = grill.drop + grill.bar
    assert info.grill_top_z == pytest.approx(lift)
    # The blocks are raised by the grill, the fracture with them.
    assert info.fracture_floor_z == pytest.approx(plain_info.fracture_floor_z + lift)
    assert info.inlet_center[2] == pytest.approx(plain_info.inlet_center[2] + lift)
    p = sim.particles()
    wall = p["kind"] == 1
    s = p["s_sf"][wall]
    coat = fracsph.calibrated(grill.coating, dx=DX)["s_sf"]
    pmma = fracsph.calibrated("water-pmma", dx=DX)["s_sf"]
    assert coat < 0.5 * pmma              # hydrophobic: it adheres less than PMMA
    on_bar = s == coat
    assert on_bar.sum() == info.wall_particles["grill"] > 0
    assert np.all(s[~on_bar] == pmma)
    assert np.all(p["s_sf"][~wall] == 0.0)
    # The bar under the front edge: between the drop and the blocks' foot, centred on x = 0,
    # one bar's width wide, and every site once.
    bar = p["position"][wall][on_bar]
    assert bar[:, 2].min() > grill.drop and bar[:, 2].max() < lift
    assert bar[:, 0].min() > -0.5 * grill.bar and bar[:, 0].max() < 0.5 * grill.bar
    assert len(np.unique(np.rint(p["position"][wall] / (0.01 * DX)).astype(np.int64), axis=0)) == wall.sum()
    # Without a grill no wall has its own s_sf: the case carries none.
    assert "s_sf" not in plain.particles()


@pytest.mark.parametrize("grill, key", [
    (dict(offset=0.2e-3), "grill.offset"),
    (dict(bar=0.7e-3), "grill.bar"),
    (dict(drop=1e-3), "grill.drop"),
    (dict(offset=0.025), "grill.offset"),     # no bar within the scene
    (dict(coating="no-such-coating"), "calibration"),
])
def test_bad_grills_are_refused_by_name(grill, key):
    with pytest.raises(fracsph.CaseError) as err:
        scenes.fracture_intersection(dx=DX, output=fracsph.Output(quiet=True), grill=scenes.Grill(**grill))
    assert err.value.key == key
