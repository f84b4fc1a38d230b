"""Pictures: the face's thickness map (numbers first), then the PNGs a person looks at."""
import numpy as np
import pytest

from fracsph import CaseError, pictures

DX = 5e-4


def test_face_thickness_of_a_film_three_layers_thick():
    # A film of 3 layers in front of the face x = 0, 10 x 20 cells: 3 dx thick everywhere in it.
    g = (np.arange(10) + 0.5) * DX, (np.arange(20) + 0.5) * DX
    film = np.array([(-(k + 0.5) * DX, y, z) for k in range(3) for y in g[0] for z in g[1]])
    behind = np.array([[DX, 0.5 * DX, 0.5 * DX]])   # behind the face: not water on it
    thick, ey, ez = pictures.face_thickness(np.concatenate([film, behind]), dx=DX, lateral_range=(0, 10 * DX),
                                            vertical_range=(0, 20 * DX))
    assert thick.shape == (20, 10)
    assert np.allclose(thick, 3 * DX)
    with pytest.raises(CaseError):
        pictures.face_thickness(film, dx=0.0)


def test_front_view_and_scale_plot_write_pngs(tmp_path):
    pytest.importorskip("matplotlib")
    rng = np.random.default_rng(1)
    drop = rng.normal([-1e-3, 5e-3, 1e-2], 5e-4, size=(200, 3))
    p = pictures.front_view(drop, dx=DX, path=str(tmp_path / "front.png"), lateral_range=(0, 0.01),
                            vertical_range=(0, 0.02), inlet=(5e-3, 0.018), fracture=(0.005, 0.0075), title="test")
    assert (tmp_path / "front.png").stat().st_size > 1000 and p.endswith("front.png")
    scale = {"time_s": np.linspace(0, 1, 11), "outflow_kg": np.linspace(0, 1e-4, 11),
             "outflow_read_ml": np.floor(np.linspace(0, 1e-4, 11) / 1000 * 1e6 / 0.1) * 0.1,
             "injected_kg": np.linspace(0, 2e-4, 11)}
    pictures.scale_plot(scale, rho0=1000.0, path=str(tmp_path / "scale.png"))
    assert (tmp_path / "scale.png").stat().st_size > 1000
    assert not list(tmp_path.glob("*.tmp.png"))
    with pytest.raises(CaseError):
        pictures.scale_plot({k: v[:0] for k, v in scale.items()}, rho0=1000.0, path=str(tmp_path / "x.png"))


def test_movie_writes_a_gif_with_one_picture_per_frame_and_no_temporary_file(tmp_path):
    pytest.importorskip("matplotlib")
    image = pytest.importorskip("PIL.Image")
    rng = np.random.default_rng(2)
    drop = rng.normal([-1e-3, 5e-3, 0.0], 5e-4, size=(200, 3))
    frames = [(0.1 * k, drop + [0, 0, 0.015 - 4e-3 * k]) for k in range(5)]
    view = dict(dx=DX, lateral_range=(0, 0.01), vertical_range=(0, 0.02), inlet=(5e-3, 0.018), fracture=(0.005, 0.0075))
    path = pictures.movie(frames[:3], str(tmp_path / "run.gif"), title="test", **view)
    with image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 3
    # Five frames, at most three: the first, the middle and the last.
    pictures.movie(frames, str(tmp_path / "five.gif"), max_frames=3, **view)
    with image.open(tmp_path / "five.gif") as gif:
        assert gif.n_frames == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["five.gif", "run.gif"]
    assert (tmp_path / "run.gif").stat().st_size < 200_000
    with pytest.raises(CaseError):
        pictures.movie([], str(tmp_path / "none.gif"), dx=DX)
