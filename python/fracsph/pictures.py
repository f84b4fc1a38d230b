"""Pictures people would rather look at than read (issue 20 s5): the front view of a fracture
face as the lab photographs it (Figs. 5, 8), a short movie of it over a run's frames, and the
digital scale against time (Fig. 7).

    from fracsph import analysis, pictures
    frame = analysis.read_frame("OUT/frames/frame_000010.h5")
    pictures.front_view(frame["position"], dx=5e-4, path="front.png", inlet=(y, z), fracture=(z_f, z_r))
    pictures.scale_plot(sim.scale, rho0=930.0, path="scale.png")
    pictures.movie([analysis.read_frame(p) for p in paths], "run.gif", dx=5e-4, inlet=(y, z))

They write PNG (GIF) atomically (a temporary file renamed into place). matplotlib is needed (the
package's `plot` extra); without it they raise ImportError naming it.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import CaseError


def face_thickness(positions, *, dx, face_x=0.0, lateral_axis=1, vertical_axis=2, lateral_range=None,
                   vertical_range=None):
    """The water's thickness on the face x = face_x (water on the x < face_x side) in cells of
    dx across it: per cell the largest face_x - x + dx/2 of the particles in it (a particle is
    dx thick), 0 where there is none. Returns (thickness (nz, ny) [m], lateral edges, vertical
    edges); only particles in front of the face count."""
    p = np.asarray(positions, float).reshape(-1, 3)
    if not (dx > 0):
        raise CaseError(f"dx = {dx!r}: must be > 0 (m)", key="dx", value=repr(dx), allowed="(0, inf) m")
    front = p[:, 0] < face_x
    p = p[front]
    lat, ver = p[:, lateral_axis], p[:, vertical_axis]
    lr = lateral_range or ((lat.min(), lat.max()) if len(p) else (0.0, dx))
    vr = vertical_range or ((ver.min(), ver.max()) if len(p) else (0.0, dx))
    ny = max(1, int(np.ceil((lr[1] - lr[0]) / dx)))
    nz = max(1, int(np.ceil((vr[1] - vr[0]) / dx)))
    ey = lr[0] + dx * np.arange(ny + 1)
    ez = vr[0] + dx * np.arange(nz + 1)
    thick = np.zeros((nz, ny))
    iy = np.clip(((lat - lr[0]) / dx).astype(int), 0, ny - 1)
    iz = np.clip(((ver - vr[0]) / dx).astype(int), 0, nz - 1)
    np.maximum.at(thick, (iz, iy), face_x - p[:, 0] + 0.5 * dx)
    return thick, ey, ez


def _save(fig, path):
    tmp = f"{path}.tmp.png"
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)


def _face_axes(ax, *, inlet, fracture, title, grill=None, legend=True):
    """The front view's marks: the fracture band, the grill's bars (their bottom and top heights
    [m]), the inlet (one (lateral, vertical) point [m] or a list of them: every tube), axes in
    mm, the title and, with `legend`, the legend."""
    if fracture is not None:
        ax.axhspan(fracture[0] * 1e3, fracture[1] * 1e3, color="0.6", alpha=0.5, label="horizontal fracture")
    if grill is not None:
        ax.axhspan(grill[0] * 1e3, grill[1] * 1e3, color="darkorange", alpha=0.35, label="grill bar (hydrophobic)")
    if inlet is not None and len(inlet):
        points = np.atleast_2d(np.asarray(inlet, float)) * 1e3
        ax.plot(points[:, 0], points[:, 1], "v", color="crimson", label="tube inlet" if len(points) == 1 else "tube inlets")
    ax.set_xlabel("across the face [mm]")
    ax.set_ylabel("height [mm]")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title, fontsize=9)
    if legend and (fracture is not None or inlet is not None or grill is not None):
        # Below the axes: inside, it hid the water at the blocks' foot.
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=7, ncol=2, frameon=False)


def _thickness_maps(position_sets, *, dx, face_x, lateral_range, vertical_range):
    """face_thickness of each set of positions on one grid, and the largest thickness [mm] over
    all of them (at least 0.5: one colour scale for every panel or movie frame)."""
    maps = [face_thickness(p, dx=dx, face_x=face_x, lateral_range=lateral_range, vertical_range=vertical_range)
            for p in position_sets]
    return maps, max(max(float(m[0].max()) for m in maps) * 1e3, 0.5)


def _shown(thick):
    """A thickness map [m] as drawn: mm, and no colour where there is no water."""
    return np.where(thick > 0, thick * 1e3, np.nan)


def _face_figure(plt, ey, ez, *, panels=1, height=6.0, legend_room=0.9):
    """A figure of `panels` front views of the face's extent (lateral edges ey, vertical ez [m])
    side by side, each `height` inches tall with the face's own aspect (a wide strip gets a wide
    figure, not a tall one with a long colour bar), plus room for the colour bar and the
    legend below."""
    aspect = float(ey[-1] - ey[0]) / max(float(ez[-1] - ez[0]), 1e-12)
    panel_width = min(max(height * aspect, 1.4), 9.0)
    fig, axes = plt.subplots(1, panels, figsize=(panels * (panel_width + 0.4) + 1.3, height + legend_room),
                             squeeze=False)
    return fig, axes[0]


def _colour_bar(fig, mesh, ax):
    """The thickness colour bar beside `ax` (or the last of several), as tall as the face."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    cax = make_axes_locatable(ax).append_axes("right", size=0.15, pad=0.1)
    fig.colorbar(mesh, cax=cax, label="water thickness on the face [mm]")


def front_view(positions, *, dx, path, face_x=0.0, lateral_range=None, vertical_range=None, inlet=None,
               fracture=None, title=None, grill=None):
    """A PNG of the face seen from the front: water coloured by its thickness [mm], the inlet
    (lateral, vertical) [m] marked (or a list of them: every tube), the fracture (floor, roof)
    and the grill's bars (bottom, top) heights [m] drawn as bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    maps, vmax = _thickness_maps([positions], dx=dx, face_x=face_x, lateral_range=lateral_range,
                                 vertical_range=vertical_range)
    thick, ey, ez = maps[0]
    fig, (ax,) = _face_figure(plt, ey, ez)
    im = ax.pcolormesh(ey * 1e3, ez * 1e3, _shown(thick), cmap="Blues", vmin=0.0, vmax=vmax)
    _face_axes(ax, inlet=inlet, fracture=fracture, title=title, grill=grill)
    _colour_bar(fig, im, ax)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return path


def front_views(panels, *, dx, path, face_x=0.0, lateral_range=None, vertical_range=None, inlet=None, fracture=None,
                title=None):
    """One PNG of several front views side by side (the paper's Fig. 5: the regimes against flow
    rate): `panels` is a list of (label, positions (N, 3) [m]); one colour scale of water
    thickness [mm] for all of them; the inlet and the fracture marked as in front_view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = list(panels)
    if not panels:
        raise CaseError("front_views: no panels", key="panels", value="[]", allowed="one panel or more")
    maps, vmax = _thickness_maps([p for _, p in panels], dx=dx, face_x=face_x, lateral_range=lateral_range,
                                 vertical_range=vertical_range)
    fig, axes = _face_figure(plt, maps[0][1], maps[0][2], panels=len(panels), height=4.5, legend_room=0.5)
    for k, (ax, (label, _), (thick, ey, ez)) in enumerate(zip(axes, panels, maps)):
        mesh = ax.pcolormesh(ey * 1e3, ez * 1e3, _shown(thick), cmap="Blues", vmin=0.0, vmax=vmax)
        _face_axes(ax, inlet=inlet, fracture=fracture, title=label, legend=False)
        ax.title.set_fontsize(8)
        ax.set_xlabel("across [mm]", fontsize=8)
        if k:
            ax.set_ylabel("")
    _colour_bar(fig, mesh, axes[-1])
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return path


def _time_and_positions(frame):
    """(time [s], fluid positions) of a (time, positions) pair or an analysis.read_frame dict."""
    if isinstance(frame, dict):
        pos = np.asarray(frame["position"], float).reshape(-1, 3)
        if "kind" in frame:
            pos = pos[np.asarray(frame["kind"]) == 0]
        return float(frame["attrs"]["time"]), pos
    t, pos = frame
    return float(t), np.asarray(pos, float).reshape(-1, 3)


def movie(frames, path, *, dx, face_x=0.0, lateral_range=None, vertical_range=None, inlet=None, fracture=None,
          title=None, max_frames=60, fps=8, dpi=60, grill=None):
    """An animated GIF of the front view (front_view's picture, its colour scale fixed over the
    movie) over `frames`: (time [s], positions (N, 3) [m]) pairs or analysis.read_frame dicts,
    in time order, each titled with its time. At most `max_frames` of them, taken evenly (first
    and last included), `fps` a second, at `dpi` (60: a few hundred pixels a side, the face's own
    aspect; tens of kB a frame at most). Written atomically (PATH.tmp.gif renamed into place). Needs matplotlib
    and Pillow (matplotlib's own dependency); without them it raises ImportError."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import PIL  # noqa: F401  (PillowWriter's; named here so that its absence is an ImportError)
    from matplotlib.animation import PillowWriter

    frames = list(frames)
    if not frames:
        raise CaseError("movie: no frames", key="frames", value="[]", allowed="one frame or more")
    if not (int(max_frames) >= 1):
        raise CaseError(f"max_frames = {max_frames!r}: must be >= 1", key="max_frames", value=repr(max_frames),
                        allowed="1, 2, ...")
    keep = np.unique(np.round(np.linspace(0, len(frames) - 1, min(len(frames), int(max_frames)))).astype(int))
    shots = [_time_and_positions(frames[k]) for k in keep]
    front = np.concatenate([p[p[:, 0] < face_x] for _, p in shots])

    def span(axis, given):
        if given is not None:
            return given
        return (float(front[:, axis].min()), float(front[:, axis].max())) if len(front) else (0.0, dx)

    lr, vr = span(1, lateral_range), span(2, vertical_range)
    maps, vmax = _thickness_maps([p for _, p in shots], dx=dx, face_x=face_x, lateral_range=lr, vertical_range=vr)
    ey, ez = maps[0][1], maps[0][2]
    fig, (ax,) = _face_figure(plt, ey, ez, height=4.8)
    mesh = ax.pcolormesh(ey * 1e3, ez * 1e3, _shown(maps[0][0]), cmap="Blues", vmin=0.0, vmax=vmax)
    label = (lambda t: f"{title}, t = {t:.2f} s") if title else (lambda t: f"t = {t:.2f} s")
    _face_axes(ax, inlet=inlet, fracture=fracture, title=label(shots[0][0]), grill=grill)
    _colour_bar(fig, mesh, ax)
    fig.tight_layout()
    tmp = f"{path}.tmp.gif"
    try:
        writer = PillowWriter(fps=fps)
        with writer.saving(fig, tmp, dpi):
            for (t, _), (thick, _, _) in zip(shots, maps):
                mesh.set_array(_shown(thick).ravel())
                ax.set_title(label(t), fontsize=9)
                writer.grab_frame()
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def scale_plot(scale, *, rho0, path, title=None):
    """A PNG of the digital scale (Simulation.scale, or OUT/scale.csv read as columns): the mass
    on the scale, as the balance reads it and exact, and the mass injected, as volumes [mL] of
    fluid of density `rho0` [kg/m^3] (the scale's own conversion), against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(scale["time_s"])
    if len(t) == 0:
        raise CaseError("the scale has no rows: run with Output(scale_every=...)", key="scale", value="empty",
                        allowed="rows")
    if not (rho0 > 0):
        raise CaseError(f"rho0 = {rho0!r}: must be > 0 (kg/m^3)", key="rho0", value=repr(rho0), allowed="(0, inf)")
    ml = 1e6 / rho0
    fig, ax = plt.subplots(figsize=(6.0, 3.5))
    ax.step(t, np.asarray(scale["outflow_read_ml"]), where="post", label="scale reading")
    ax.plot(t, np.asarray(scale["outflow_kg"]) * ml, lw=0.8, label="on the scale, exact")
    ax.plot(t, np.asarray(scale["injected_kg"]) * ml, "--", lw=0.8, label="injected")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("volume [mL]")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return path
