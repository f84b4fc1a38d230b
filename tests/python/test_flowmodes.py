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
