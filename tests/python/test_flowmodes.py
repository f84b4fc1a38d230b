"""Flow-mode analysis on synthetic particle sets whose answer is known."""
import numpy as np
import pytest

from fracsph import CaseError, flowmodes

DX = 5e-4


def sphere(center, radius):
    n = int(np.ceil(radius / DX))
    g = np.arange(-n, n + 1) * DX
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return p[np.linalg.norm(p, axis=1) <= radius] + np.asarray(center)


def cylinder(top, length, radius, y=0.0):
    """A thread down the face (axis -z) from height `top`."""
    zs = top - np.arange(0, int(round(length / DX)) + 1) * DX
    n = int(np.ceil(radius / DX))
    g = np.arange(-n, n + 1) * DX
    xy = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    xy = xy[np.linalg.norm(xy, axis=1) <= radius]
    return np.array([(-x - radius, y + yy, z) for z in zs for x, yy in xy])


def test_a_train_of_spheres_is_droplets_on_one_trail():
    pts = np.concatenate([sphere((-1e-3, 0.0, 0.02 - k * 5e-3), 1e-3) for k in range(4)])
    s = flowmodes.classify(pts, dx=DX, inlet_height=0.021, rivulet_length=0.01)
    assert s.mode == "droplet" and s.droplets == 4 and s.rivulets == 0 and s.trails == 1


def test_a_thread_from_the_inlet_is_a_rivulet():
    s = flowmodes.classify(cylinder(0.02, 0.015, 6e-4), dx=DX, inlet_height=0.02, rivulet_length=0.01)
    assert s.mode == "rivulet" and s.rivulets == 1 and s.trails == 1
    short = flowmodes.classify(cylinder(0.02, 0.004, 6e-4), dx=DX, inlet_height=0.02, rivulet_length=0.01)
    assert short.mode == "droplet"   # a drop still forming at the inlet


def test_a_merged_pair_is_one_component():
    pts = np.concatenate([sphere((0, 0, 0), 1e-3), sphere((0, 0, 2e-3), 1e-3)])
    labels, count = flowmodes.components(pts, 1.5 * DX)
    assert count == 1
    apart = np.concatenate([sphere((0, 0, 0), 1e-3), sphere((0, 0, 4e-3), 1e-3)])
    assert flowmodes.components(apart, 1.5 * DX)[1] == 2


def test_a_rivulet_with_detached_drops_is_mixed_and_two_threads_are_two_trails():
    pts = np.concatenate([cylinder(0.02, 0.012, 6e-4), sphere((-1e-3, 0.0, 0.002), 1e-3)])
    assert flowmodes.classify(pts, dx=DX, inlet_height=0.02, rivulet_length=0.01).mode == "mixed"
    two = np.concatenate([cylinder(0.02, 0.012, 6e-4, y=0.0), cylinder(0.02, 0.012, 6e-4, y=0.01)])
    s = flowmodes.classify(two, dx=DX, inlet_height=0.02, rivulet_length=0.01)
    assert s.trails == 2 and s.rivulets == 2


def test_scale_figures_and_fracture_storage():
    scale = {"time_s": np.array([0.0, 1.0, 2.0, 3.0]), "outflow_kg": np.array([0.0, 0.0, 1e-6, 3e-6]),
             "injected_kg": np.array([0.0, 2e-6, 4e-6, 6e-6])}
    assert flowmodes.first_arrival(scale) == 2.0
    assert np.allclose(flowmodes.bypass_ratio(scale), [0.0, 0.0, 0.25, 0.5])
    assert flowmodes.first_arrival({"time_s": [0.0], "outflow_kg": [0.0]}) is None
    pts = np.array([[1e-3, 0, 0.0205], [-1e-3, 0, 0.0205], [1e-3, 0, 0.03]])
    assert flowmodes.fracture_mass(pts, [1.0, 2.0, 4.0], floor_z=0.02, roof_z=0.0225) == 1.0


def test_bad_parameters_are_refused():
    with pytest.raises(CaseError):
        flowmodes.classify(np.zeros((1, 3)), dx=DX, inlet_height=0.0, rivulet_length=0.0)
    with pytest.raises(CaseError):
        flowmodes.components(np.zeros((2, 3)), 0.0)


def test_components_join_a_body_across_a_periodic_face_only_when_told():
    from fracsph import flowmodes

    dx = 5e-4
    pts = np.array([[0.5 * dx, 0, 0], [1.5 * dx, 0, 0], [0.02 - 0.5 * dx, 0, 0], [0.01, 0, 0.005]])
    _, open_count = flowmodes.components(pts, 1.5 * dx)
    labels, count = flowmodes.components(pts, 1.5 * dx, period=(0.02, 0, 0))
    assert open_count == 3 and count == 2
    assert labels[0] == labels[1] == labels[2] != labels[3]


RHO0, M = 1000.0, 1.25e-7          # a particle of 0.125 uL: volume = particles * M / RHO0


def tracker(**kw):
    kw.setdefault("inlet_height", 0.05)     # far above: nothing here starts at the inlet
    return flowmodes.FlowTracker(dx=DX, rho0=RHO0, rivulet_length=0.01, **kw)


def add(tr, t, bodies, velocity=None):
    """A frame of `bodies` [(ids, positions)], every particle of mass M."""
    ids = np.concatenate([i for i, _ in bodies])
    pos = np.concatenate([p for _, p in bodies])
    vel = None if velocity is None else np.tile(velocity, (len(pos), 1))
    return tr.add(t, pos, ids, masses=np.full(len(pos), M), velocities=vel)


def test_a_sphere_sliding_down_at_a_known_speed_gives_that_speed_and_its_volume():
    drop = sphere((-1e-3, 0.0, 0.03), 1e-3)
    ids = np.arange(len(drop)) + 100
    tr = tracker()
    for k in range(5):                      # 0.05 m/s down, a frame every 0.02 s
        add(tr, 0.02 * k, [(ids, drop - [0, 0, 0.05 * 0.02 * k])], velocity=(0.0, 0.0, -0.05))
    (row,) = tr.tracks()
    assert row["frames"] == 5 and row["seen_s"] == [0.0, 0.08] and row["end"] == "last frame"
    assert row["speed_m_s"] == pytest.approx(0.05, rel=1e-9) and row["max_speed_m_s"] == pytest.approx(0.05, rel=1e-9)
    assert row["particle_speed_m_s"] == pytest.approx(0.05, rel=1e-12)
    assert row["volume_m3"] == pytest.approx(len(drop) * M / RHO0, rel=1e-12)
    assert row["volume_ml"] == pytest.approx(len(drop) * M / RHO0 * 1e6, rel=1e-12)
    assert row["detached_s"] is None and row["merged_from"] == [] and row["split_from"] is None
    s = tr.summary()
    assert s["mode_time_s"] == pytest.approx({"droplet": 0.08, "mixed": 0.0, "rivulet": 0.0, "none": 0.0})
    assert s["away_droplets"] == 1 and s["droplet_speed_m_s"]["median"] == pytest.approx(0.05, rel=1e-9)
    assert s["droplet_volume_m3"]["max"] == pytest.approx(len(drop) * M / RHO0) and s["events"] == []


def test_two_spheres_that_merge_give_a_merge_event_and_one_track_after():
    big, small = sphere((-2e-3, 0.0, 0.02), 1.5e-3), sphere((-2e-3, 4e-3, 0.02), 1e-3)
    ib, i_s = np.arange(len(big)), np.arange(len(small)) + len(big)
    tr = tracker()
    assert len(add(tr, 0.0, [(ib, big), (i_s, small)]).components) == 2
    state = add(tr, 0.1, [(ib, big), (i_s, small - [0, 1e-3, 0])])   # 1 dx apart: one body
    assert len(state.components) == 1
    add(tr, 0.2, [(ib, big), (i_s, small - [0, 1e-3, 0])])
    rows = tr.tracks()
    assert len(rows) == 2
    assert rows[0]["merged_from"] == [1] and rows[0]["end"] == "last frame" and rows[0]["frames"] == 3
    assert rows[1]["merged_into"] == 0 and rows[1]["end"] == "merged" and rows[1]["seen_s"] == [0.0, 0.0]
    assert rows[0]["max_volume_m3"] == pytest.approx((len(big) + len(small)) * M / RHO0)
    assert [(e["t_s"], e["event"], e["track"], e["from"]) for e in tr.summary()["events"]] == [(0.1, "merge", 0, [1])]


def test_a_blob_at_the_inlet_that_splits_gives_a_split_and_a_detached_droplet():
    upper, lower = sphere((-2e-3, 0.0, 0.02), 1.5e-3), sphere((-2e-3, 0.0, 0.02 - 2.5e-3), 1e-3)
    iu, il = np.arange(len(upper)), np.arange(len(lower)) + len(upper)
    tr = tracker(inlet_height=0.0215)
    assert len(add(tr, 0.0, [(iu, upper), (il, lower)]).components) == 1
    add(tr, 0.1, [(iu, upper), (il, lower - [0, 0, 3e-3])])
    add(tr, 0.2, [(iu, upper), (il, lower - [0, 0, 6e-3])])
    rows = tr.tracks()
    assert len(rows) == 2 and rows[1]["split_from"] == 0 and rows[0]["detached_s"] is None
    assert rows[1]["detached_s"] == 0.1 and rows[1]["volume_m3"] == pytest.approx(len(lower) * M / RHO0)
    assert rows[1]["speed_m_s"] == pytest.approx(3e-3 / 0.1)
    s = tr.summary()
    assert [(e["t_s"], e["event"], e["track"]) for e in s["events"]] == [(0.1, "split", 0), (0.1, "detach", 1)]
    assert s["events"][0]["into"] == [1] and s["detached_droplets"] == 1 and s["away_droplets"] == 1


def test_a_drop_that_passes_below_the_fracture_floor_crosses_and_one_that_stops_is_held():
    a, b = sphere((-1e-3, 0.0, 0.0), 1e-3), sphere((-1e-3, 6e-3, 0.0), 1e-3)
    ia, ib = np.arange(len(a)), np.arange(len(b)) + len(a)
    tr = tracker(fracture=(0.005, 0.0075))
    # a: above the roof, at it, through, below the floor; b: to the roof, into the fracture, back up.
    for t, za, (xb, zb) in [(0.0, 0.012, (0.0, 0.012)), (0.1, 0.009, (0.0, 0.009)), (0.2, 0.006, (1e-3, 0.0075)),
                            (0.3, 0.002, (0.0, 0.01))]:
        add(tr, t, [(ia, a + [0, 0, za]), (ib, b + [1e-3 + xb, 0, zb])])
    ra, rb = tr.tracks()
    assert ra["reached_fracture_s"] == 0.2 and ra["crossed_fracture_s"] == 0.3 and not ra["held"]
    assert rb["reached_fracture_s"] == 0.2 and rb["entered_fracture_s"] == 0.2 and rb["crossed_fracture_s"] is None
    assert rb["held"] and rb["pulled_back_s"] == 0.3 and ra["pulled_back_s"] is None
    s = tr.summary()
    assert s["first_reach_fracture_s"] == 0.2 and s["first_cross_fracture_s"] == 0.3
    assert s["crossing_droplets"] == 1 and s["held_droplets"] == 1 and s["max_trails"] == 2
    assert [(e["t_s"], e["event"], e["track"]) for e in s["events"]] == [
        (0.2, "reach_fracture", 0), (0.2, "reach_fracture", 1), (0.2, "enter_fracture", 1), (0.3, "cross_fracture", 0),
        (0.3, "pulled_back", 1)]


def test_a_drop_that_crosses_the_floor_and_is_pulled_back_is_the_fig8_event_and_one_that_falls_on_is_not():
    """Kordilla et al. 2016 Fig. 8: a drop starts to bypass the fracture (below its floor) and is
    pulled back into it. The drop that comes back gives the body's event and its particles in
    returned_fluid; the drop that falls on gives neither, and a drop that only dips 1 dx under
    the floor (inside the hysteresis) gives nothing either."""
    a, b, c = (sphere((-1e-3, y, 0.0), 1e-3) for y in (0.0, 6e-3, 12e-3))
    ia, ib, ic = np.arange(len(a)), np.arange(len(b)) + len(a), np.arange(len(c)) + len(a) + len(b)
    floor = 0.005
    tr = tracker(fracture=(floor, 0.0075))
    # bottoms (centre - 1 mm): a to 2 mm under the floor and back to 1.5 mm above it; b falls on;
    # c dips to 0.5 mm (1 dx) under the floor and comes back.
    for t, za, zb, zc in [(0.0, 0.012, 0.012, 0.012), (0.1, 0.004, 0.004, 0.0055), (0.2, 0.0075, 0.0, 0.0075)]:
        add(tr, t, [(ia, a + [0, 0, za]), (ib, b + [0, 0, zb]), (ic, c + [0, 0, zc])])
    ra, rb, rc = tr.tracks()
    assert ra["crossed_fracture_s"] == 0.1 and ra["returned_across_fracture_s"] == 0.2
    assert rb["returned_across_fracture_s"] is None and rc["returned_across_fracture_s"] is None
    s = tr.summary()
    assert [e["track"] for e in s["events"] if e["event"] == "returned_across_fracture"] == [0]
    back = s["returned_fluid"]
    below = a[:, 2] + 0.004 < floor - 2 * DX        # a's particles that went 2 dx under the floor
    came_back = below & (a[:, 2] + 0.0075 > floor + DX)
    assert back["particles"] == came_back.sum() > 0 and back["first_s"] == 0.2
    assert back["mass_kg"] == pytest.approx(came_back.sum() * M) and back["returns"][0]["track"] == 0


def test_a_body_whose_lower_part_snaps_off_below_the_floor_is_not_pulled_back():
    """A drop hanging across the floor's plane whose lower part snaps off and falls: the upper part
    keeps the track and is wholly above the floor again, but the particles that were under the
    floor are not back in it, so it is not the Fig. 8 event, and no particle came back."""
    upper, lower = sphere((-2e-3, 0.0, 0.0), 1.5e-3), sphere((-2e-3, 0.0, 0.0), 1e-3)
    iu, il = np.arange(len(upper)), np.arange(len(lower)) + len(upper)
    tr = tracker(fracture=(0.005, 0.0075))
    # Centres (upper, lower): joined above the fracture (surfaces 1 dx apart: one body); hanging
    # across the floor's plane (upper's bottom 6 mm, lower's 3.5 mm: under floor - 2 dx); the lower
    # part 3 mm further down, apart.
    for t, zu, zl in [(0.0, 0.0175, 0.0145), (0.1, 0.0075, 0.0045), (0.2, 0.0075, 0.0015)]:
        add(tr, t, [(iu, upper + [0, 0, zu]), (il, lower + [0, 0, zl])])
    rows = tr.tracks()
    assert rows[0]["crossed_fracture_s"] == 0.1 and rows[0]["returned_across_fracture_s"] is None
    assert len(rows) == 2 and rows[1]["split_from"] == 0
    assert tr.summary()["returned_fluid"]["particles"] == 0


def test_the_tracker_gives_classify_s_state_and_refuses_time_going_back():
    pts = np.concatenate([cylinder(0.02, 0.012, 6e-4), sphere((-1e-3, 0.0, 0.002), 1e-3)])
    tr = flowmodes.FlowTracker(dx=DX, rho0=RHO0, inlet_height=0.02, rivulet_length=0.01)
    state = tr.add(1.0, pts, np.arange(len(pts)))
    ref = flowmodes.classify(pts, dx=DX, inlet_height=0.02, rivulet_length=0.01)
    assert (state.mode, state.trails, state.components) == (ref.mode, ref.trails, ref.components)
    assert state.mode == "mixed" and state.trails == 1
    assert [r["rivulet"] for r in tr.tracks()] == [True, False]
    with pytest.raises(CaseError):
        tr.add(1.0, pts, np.arange(len(pts)))


def test_a_body_across_the_periodic_face_is_one_body_of_its_own_width_on_one_trail():
    """On a strip periodic across the face (width W), a drop cut by y = 0 = W is one body whose
    lateral extent is its own (unwrapped), and a trail that runs over the face counts once."""
    w = 0.01
    drop = sphere((-1e-3, 0.0, 0.01), 1e-3)
    drop[:, 1] = np.mod(drop[:, 1], w)              # half of it near y = W, half near y = 0
    plain = flowmodes.classify(drop, dx=DX, inlet_height=0.03, rivulet_length=0.01)
    s = flowmodes.classify(drop, dx=DX, inlet_height=0.03, rivulet_length=0.01, period=(0.0, w, 0.0))
    assert len(plain.components) == 2 and plain.trails == 2      # not told: two bodies, two paths
    assert len(s.components) == 1 and s.trails == 1
    lo, hi = s.components[0].lateral
    assert hi - lo == pytest.approx(2e-3, abs=1.01 * DX)        # its own width, not the strip's
    # A second drop beside the first, 3 mm away across the face, is a second trail.
    other = sphere((-1e-3, 4e-3, 0.005), 1e-3)
    two = flowmodes.classify(np.concatenate([drop, other]), dx=DX, inlet_height=0.03, rivulet_length=0.01,
                             period=(0.0, w, 0.0))
    assert two.trails == 2
