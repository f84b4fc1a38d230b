"""The references the measurements are compared with (fracsph.references): the spherical cap and
its centroid, the Young-Laplace drop and its root finder, the sessile reference table; and the
lattices that fill them (whole and quarter drops)."""
import pytest

import fracsph
from fracsph import geometry


def test_cap_angle_formula():
    import numpy as np

    from fracsph import references

    # A hemisphere of radius 1: height 1, volume 2 pi / 3 -> 90 deg; a cap of angle 60 deg.
    assert references.cap_angle_deg(1.0, 2 * np.pi / 3) == pytest.approx(90.0, abs=1e-9)
    R, th = 1.0, np.radians(60.0)
    H = R * (1 - np.cos(th))
    V = np.pi * H * H * (3 * R - H) / 3
    assert references.cap_angle_deg(H, V) == pytest.approx(60.0, abs=1e-9)


def test_sessile_reference_and_initial_cap():
    import numpy as np

    from fracsph import references

    table = references.reference_table()
    assert references.reference_height(table, 0.1, 65.0) == pytest.approx(2.3424e-3)
    mid = references.reference_height(table, 0.1, 55.0)
    assert mid == pytest.approx(0.5 * (1.7724e-3 + 2.3424e-3))
    with pytest.raises(fracsph.CaseError, match="outside the reference table"):
        references.reference_height(table, 0.1, 120.0)
    a = 2.5e-4
    pts, height, base = geometry.lattice_cap(0.05e-6, 65.0, a)
    assert len(pts) * a ** 3 == pytest.approx(0.05e-6, rel=0.05)   # the lattice fills the cap's volume
    assert pts[:, 2].min() > 0 and pts[:, 2].max() < height
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < base


def test_the_young_laplace_root_finder_brackets_steep_and_flat_roots_and_refuses_a_bracket_without_one():
    """references._bracketed_root (Illinois regula falsi): a root of x^2 - 2, of a steep exponential
    (where plain regula falsi creeps from one end), an end that is the root, and no sign change."""
    import math

    from fracsph import references

    x, _ = references._bracketed_root(lambda x: x * x - 2.0, 0.0, 2.0, 1e-12)
    assert x == pytest.approx(math.sqrt(2.0), abs=1e-12)
    calls = []
    x, _ = references._bracketed_root(lambda x: (calls.append(x), math.exp(10 * x) - 1e4)[1], -1.0, 1.0, 1e-12)
    assert x == pytest.approx(math.log(1e4) / 10, abs=1e-12) and len(calls) < 40
    assert references._bracketed_root(lambda x: x, 0.0, 2.0, 1e-9) == (0.0, 0.0)
    with pytest.raises(ValueError, match="no sign change"):
        references._bracketed_root(lambda x: x + 5.0, 0.0, 2.0, 1e-9)


def test_young_laplace_drop_has_its_volume_down_to_a_flat_puddle_and_inverts_to_its_angle():
    """The solver's drop holds the volume asked for, also a puddle whose apex radius is far beyond
    the first bracket: 2 mL at 1 deg has b = 4e16 m, a base radius of 117 mm, and stands 1.2 %
    above the 2D limit 2 lambda_c sin(theta/2), lifted by its rim's azimuthal curvature. The
    bisection it replaced stopped at b = 10 m and returned a drop of 15 mm holding 0.024 mL; with
    an apex test scaled by b (r < 1e-12 b) every r of this puddle counted as the apex, dropped
    sin(phi)/r and gave the 2D limit itself. young_laplace_angle gives back the angle of a solved
    drop's height to its 1e-4 deg (checked on the two drops that are not puddles)."""
    import math

    import numpy as np

    from fracsph import references

    lc = math.sqrt(references.SIGMA_TABLE / (references.RHO_TABLE * references.G))
    for volume, theta in ((2e-6, 1.0), (2e-6, 65.0), (5e-9, 150.0)):
        height, base, (rs, zs) = references.young_laplace_drop(volume, theta)
        held = math.pi * np.sum((0.5 * (rs[1:] + rs[:-1])) ** 2 * np.diff(zs))
        assert held == pytest.approx(volume, rel=1e-6)
        assert rs[-1] == base and zs[-1] == height
        if theta > 10.0:      # a puddle's inversion shoots 2e4-step meridians: seconds
            assert references.young_laplace_angle(volume, height) == pytest.approx(theta, abs=2e-4)
        else:
            assert 1.005 < height / (2 * lc * math.sin(math.radians(theta / 2))) < 1.05 and base > 0.1


def test_young_laplace_drop_reproduces_the_reference_table():
    """The start shape's solver against sessile_drop_heights.csv (computed independently): apex
    heights and base radii within 1e-3 from a cap-like drop to a puddle, for the table's three
    liquids; the lattice fills it."""
    import numpy as np

    from fracsph import references
    from fracsph.measurements import sessile_drops

    rows = [r for r in references.reference_table()
            if r["volume_mL"] in (0.005, 0.1, 2.0) and r["theta_deg"] in (45.0, 65.0, 90.0)]
    assert len(rows) == 27
    for r in rows:
        height, base, _ = references.young_laplace_drop(r["volume_mL"] * 1e-6, r["theta_deg"], r["rho_kg_m3"], r["sigma_N_m"])
        assert height * 1e3 == pytest.approx(r["height_mm"], rel=1e-3)
        assert base * 1e3 == pytest.approx(r["base_radius_mm"], rel=1e-3)
    a = 2.5e-4
    pts, height, base = references.young_laplace_points(0.2e-6, 65.0, a)
    assert len(pts) * a ** 3 == pytest.approx(0.2e-6, rel=0.03)
    assert pts[:, 2].min() > 0 and pts[:, 2].max() < height
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < base
    with pytest.raises(fracsph.CaseError, match="start_shape"):
        sessile_drops.run_drop(0.01, 5e-4, start_shape="sphere")


def test_a_quarter_sessile_drop_starts_as_the_quarter_of_the_whole_drop():
    """run_drop(symmetry="quarter") fills x, y > 0 half a spacing off the mirror planes; its
    three images are the rest of the whole drop's lattice, point for point."""
    import numpy as np

    from fracsph import references
    from fracsph.measurements import sessile_drops

    a = 2.5e-4
    for make in (lambda q: references.young_laplace_points(0.05e-6, 65.0, a, quarter=q),
                 lambda q: geometry.lattice_cap(0.05e-6, 65.0, a, quarter=q)):
        quarter, hq, bq = make(True)
        whole, hw, bw = make(False)
        assert (hq, bq) == (hw, bw)
        assert quarter[:, :2].min() == pytest.approx(0.5 * a)
        images = np.concatenate([quarter * s for s in ((1, 1, 1), (-1, 1, 1), (1, -1, 1), (-1, -1, 1))])
        key = lambda p: set(map(tuple, np.rint(p / (0.5 * a)).astype(int)))
        assert len(images) == len(whole) and key(images) == key(whole)
    with pytest.raises(fracsph.CaseError, match="symmetry"):
        sessile_drops.run_drop(0.01, 5e-4, symmetry="half")


def test_cap_angle_from_centroid_inverts_the_cap():
    import numpy as np

    from fracsph import references

    for th in (20.0, 65.0, 90.0, 140.0):
        c = np.cos(np.radians(th))
        R = 1.3e-3
        V = np.pi * R ** 3 / 3 * (2 + c) * (1 - c) ** 2
        zc = R * (3 * (1 + c) ** 2 / (4 * (2 + c)) - c)
        assert references.cap_angle_from_centroid(zc, V) == pytest.approx(th, abs=1e-6)
    # hemisphere: centroid at 3R/8
    assert references.cap_angle_from_centroid(3 / 8, 2 * np.pi / 3) == pytest.approx(90.0, abs=1e-6)
    # independent of the formula: a cap filled with lattice points, its centroid measured
    a = 1e-4
    for th in (45.0, 65.0, 120.0):
        pts, _, _ = geometry.lattice_cap(0.05e-6, th, a)
        got = references.cap_angle_from_centroid(pts[:, 2].mean(), len(pts) * a ** 3)
        assert got == pytest.approx(th, abs=1.5)
