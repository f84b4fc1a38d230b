"""fracsph.analysis.nearest_neighbour_distances (a k-d tree) against the brute-force pair loop it
replaced: the same distances, bit for bit, free, periodic and on lattices with ties."""
import numpy as np
import pytest

from fracsph import analysis


def _brute_force(positions, periodic_lengths=None):
    """Every pair, the nearest image along each periodic axis: each point's nearest distance."""
    pos = np.asarray(positions, float)
    d = pos[:, None, :] - pos[None, :, :]
    if periodic_lengths is not None:
        L = np.asarray(periodic_lengths, float)
        wrap = np.isfinite(L) & (L > 0)
        d[..., wrap] -= L[wrap] * np.rint(d[..., wrap] / L[wrap])
    r2 = np.sum(d * d, axis=2)
    np.fill_diagonal(r2, np.inf)
    return np.sqrt(r2.min(axis=1))


def _lattice(n, a):
    g = np.arange(n) * a
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)


@pytest.mark.parametrize("name,points,lengths", [
    ("random", np.random.default_rng(0).uniform(0, 1e-2, (600, 3)), None),
    ("random periodic in x and y", np.random.default_rng(1).uniform(0, 1e-2, (600, 3)), (1e-2, 1e-2, np.inf)),
    # Periodic positions a little past the faces, as between list rebuilds.
    ("strays past periodic faces", np.random.default_rng(2).uniform(-1e-4, 1.01e-2, (600, 3)), (1e-2,) * 3),
    # Six neighbours equally near up to round-off: the tie goes to the smallest, as in the loop.
    ("lattice", _lattice(8, 5e-4), None),
    ("periodic lattice, one axis of length 0", _lattice(8, 5e-4) - 1e-3, (4e-3, 0.0, 4e-3)),
    ("coincident points", np.concatenate([_lattice(5, 5e-4), _lattice(5, 5e-4)[:7]]), None),
])
def test_nearest_neighbour_distances_are_the_brute_force_loops(name, points, lengths):
    got = analysis.nearest_neighbour_distances(points, lengths)
    assert np.array_equal(got, _brute_force(points, lengths)), name
    stats = analysis.nearest_neighbour_stats(points, lengths)
    assert stats == {"min": float(got.min()), "p01": float(np.percentile(got, 1))}


def test_a_lone_point_has_no_neighbour():
    assert analysis.nearest_neighbour_distances(np.zeros((1, 3))).tolist() == [np.inf]
