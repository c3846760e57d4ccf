"""Side-view pictures of the detailed vehicle: PNG at chosen times and an animated GIF.

Everything is drawn from the body arrays and the vehicle geometry (nothing is re-derived from
the design shape), so a picture shows what the model really holds: each link as its plate
(ground face to inner face) with its pins and guide horn, road wheels with a spoke (to see them
turn), arms, the sprocket tooth profile at its current angle, the idler, a sketch of the hull,
the ground profile under the track and, where a link is below the ground surface, the sinkage
shaded. Ground pressures per link, when given, colour the links' ground faces.

Horizontal axis: distance along the heading of the first snapshot's chassis [m]; vertical:
world z [m]; equal scales. Matplotlib with the Agg backend (no display needed).

Example::

    data = load_vehicle()
    bodies, index, _ = assemble(data)
    side_view(data, index, bodies, None, "side.png", labels=["assembled"])
    side_view(data, index, bodies, None, "sprocket.png", window=(1.4, 2.6))   # close-up
    animate(data, index, snapshots, terrain, "run.gif", labels=times)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon

from ..bodies import BodyArrays, BodyIndex
from ..conventions import rotation_matrix
from ..vehicle_data import VehicleData

LINK_COLOUR = "#303030"
PIN_COLOUR = "#b0b0b0"
GROUND_COLOUR = "#d9c7a0"
SINK_COLOUR = "#8c5a2b"
WHEEL_COLOUR = "#7a8794"
HULL_COLOUR = "#c9d3c0"
#: drawing-only proportions of the hull sketch (not physics): roof above the hull floor [m]
_HULL_SKETCH_HEIGHT = 1.45


@dataclass(frozen=True)
class SideView:
    """A written side view.

    Attributes
    ----------
    path : Path
        The image file.
    size : tuple[int, int]
        (width, height) in pixels.
    data_to_pixel : ndarray [n_panels, 2, 3]
        Affine map of each panel from (s, z) [m] to (column, row) pixels of the image (row 0
        at the top): ``pixel = A[:, :2] @ (s, z) + A[:, 2]``.
    """

    path: Path
    size: tuple[int, int]
    data_to_pixel: np.ndarray

    def pixel(self, s: float, z: float, panel: int = 0) -> tuple[int, int]:
        """(row, column) of the image pixel at view coordinates (s, z) [m]."""
        col, row = self.data_to_pixel[panel, :, :2] @ np.array([s, z]) + \
            self.data_to_pixel[panel, :, 2]
        return round(row), round(col)


class _Projector:
    """World points -> (s, z) of the view: s along a fixed heading through a fixed origin."""

    def __init__(self, heading: np.ndarray, origin: np.ndarray) -> None:
        h = np.array([heading[0], heading[1], 0.0])
        self.h = h / np.linalg.norm(h)
        self.origin = origin

    def __call__(self, p: np.ndarray) -> np.ndarray:
        d = p - self.origin
        return np.stack([d[..., :2] @ self.h[:2] + self.origin[:2] @ self.h[:2], p[..., 2]],
                        axis=-1)

    def world(self, s: np.ndarray, lateral: float) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) of view abscissae ``s`` on the line ``lateral`` left of the origin."""
        left = np.array([-self.h[1], self.h[0]])
        base = self.origin[:2] - (self.origin[:2] @ self.h[:2]) * self.h[:2] + lateral * left
        xy = base[None, :] + s[:, None] * self.h[None, :2]
        return xy[:, 0], xy[:, 1]


def _sprocket_outline(data: VehicleData, angle: float, n: int = 720) -> np.ndarray:
    """Tooth profile (x, z) in the sprocket plane: tip circle minus the gap circles."""
    g = data.geometry
    sp = data.sprocket
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    gaps = angle + np.arange(sp.n_teeth) * g.tooth_angle
    c = g.pitch_radius * np.stack([np.cos(gaps), np.sin(gaps)], axis=1)      # [T, 2]
    cu = u @ c.T                                                              # [n, T]
    disc = sp.gap_radius ** 2 - (g.pitch_radius ** 2 - cu ** 2)
    t_in = np.where(disc > 0.0, cu - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    r = np.minimum(sp.tip_radius, np.min(np.where(t_in > 0.0, t_in, np.inf), axis=1))
    return u * r[:, None]


def _shape(ax: plt.Axes, shape: Patch) -> None:
    """Add a patch without growing the data limits: the views set their limits
    themselves, and the limit update was a third of an animation frame's drawing."""
    ax.add_artist(shape)


def _draw(ax: plt.Axes, data: VehicleData, index: BodyIndex, bodies: BodyArrays,
          terrain: object | None, proj: _Projector, side: int,
          pressure: np.ndarray | None, show_colorbar: bool,
          window: tuple[float, float] | None = None) -> None:
    g = data.geometry
    tr = data.track
    rot = rotation_matrix(bodies.q)
    ch = index.chassis
    a_ch = rot[ch]
    side_sign = 1.0 if side == 0 else -1.0

    # links, their pins and guide horns
    rows = np.arange(index.links[side].start, index.links[side].stop)
    a = 0.5 * tr.pitch - 0.5 * data.sprocket.pin_sleeve_radius   # leave the hinge visible
    plate = np.array([[0.0, -a, -tr.ground_face_height], [0.0, a, -tr.ground_face_height],
                      [0.0, a, tr.inner_face_height], [0.0, -a, tr.inner_face_height]])
    go, gl = tr.guide_offset, 0.5 * tr.guide_length
    horn = np.array([[0.0, go - gl, tr.inner_face_height], [0.0, go + gl, tr.inner_face_height],
                     [0.0, go + 0.5 * gl, tr.guide_top], [0.0, go - 0.5 * gl, tr.guide_top]])
    r_l, a_l = bodies.r[rows], rot[rows]
    to_world = lambda pts: r_l[:, None, :] + np.einsum("nij,kj->nki", a_l, pts)  # noqa: E731
    plates = proj(to_world(plate))
    horns = proj(to_world(horn))
    pins = proj(to_world(g.pin_points_link))

    # ground profile and sinkage
    s_all = plates[..., 0]
    s_lo, s_hi = window or (float(s_all.min()) - 0.6, float(s_all.max()) + 0.6)
    s = np.linspace(s_lo, s_hi, 600)
    lateral = float(side_sign * data.track_y)
    gx, gy = proj.world(s, lateral)
    zg = np.zeros_like(s) if terrain is None else np.asarray(terrain.height(gx, gy), float)
    z_floor = float(zg.min()) - 0.25
    ax.fill_between(s, z_floor, zg, color=GROUND_COLOUR, lw=0, zorder=1)
    ax.plot(s, zg, color="#6b5a3a", lw=1.0, zorder=2)
    face = np.array([[0.0, -0.5 * tr.pitch, -tr.ground_face_height],
                     [0.0, 0.5 * tr.pitch, -tr.ground_face_height]])
    ground_face = proj(to_world(face))                               # [N, 2, 2] pin to pin
    zg_face = np.interp(ground_face[..., 0], s, zg)
    below = ground_face[..., 1] < zg_face - 1e-4
    sunk = [np.array([[f[0, 0], zg_face[i, 0]], [f[1, 0], zg_face[i, 1]], f[1], f[0]])
            for i, f in enumerate(ground_face) if below[i].any()]
    if sunk:
        # the rut under the links, and the undisturbed surface redrawn over the track so the
        # sinkage reads at a glance
        ax.add_collection(PolyCollection(sunk, facecolors=SINK_COLOUR, edgecolors="none",
                                         alpha=0.8, zorder=3))
        ax.plot(s, zg, color=SINK_COLOUR, lw=1.0, ls="--", zorder=8.5)

    # hull sketch (built in the chassis frame, so it pitches and rolls with the chassis)
    piv = bodies.r[ch] + g.arm_pivot_chassis[side] @ a_ch.T
    piv_v = proj(piv)
    spr = proj(bodies.r[index.sprockets[side]])
    idl = proj(bodies.r[index.idlers[side]])
    hitch = proj(bodies.r[ch] + g.hitch_chassis @ a_ch.T)
    pc = g.arm_pivot_chassis[side]
    sc = g.sprocket_hub_chassis[side]
    floor = float(pc[:, 2].max()) + 0.03
    roof = floor + _HULL_SKETCH_HEIGHT
    # the front end is the sprocket's (front drive) or the idler's (rear drive)
    ic = g.idler_hub_chassis[side]
    front, r_front = (sc, data.sprocket.tip_radius) if data.front_drive else (
        ic, data.idler.radius)
    nose = front[0] + r_front + 0.15
    rear = min(g.hitch_chassis[0], float(min(sc[0], ic[0])) - 0.3)
    sketch = np.array([[rear, floor], [pc[0, 0] + 0.2, floor], [nose, front[2] + 0.35],
                       [nose - 0.45, roof - 0.3], [nose - 1.0, roof], [rear, roof],
                       [rear, floor]])
    sketch3 = np.column_stack([sketch[:, 0], np.full(len(sketch), sc[1]), sketch[:, 1]])
    hull = proj(bodies.r[ch] + sketch3 @ a_ch.T)
    roof = float(hull[:, 1].max())
    _shape(ax, Polygon(hull[:, :2], fc=HULL_COLOUR, alpha=0.55, lw=1.0, ec="#5d6b55",
                       zorder=0.5))
    com = proj(bodies.r[ch])
    ax.plot(*com, marker="o", ms=7, mfc="white", mec="black", zorder=9)
    ax.plot(*com, marker="+", ms=7, color="black", zorder=9)
    ax.plot(*hitch, marker="s", ms=4, color="black", zorder=9)

    # arms, then every wheel (road wheels, support rollers, idler) with a spoke to see it
    # turn: one collection per kind of mark, since a frame's cost grows with its artists
    wheels = proj(bodies.r[index.wheels[side]])
    ax.add_collection(LineCollection([[p, w] for p, w in zip(piv_v, wheels, strict=True)],
                                     colors="#404850", lw=5, zorder=5, capstyle="round"))
    ax.plot(piv_v[:, 0], piv_v[:, 1], "o", ms=4, color="black", zorder=6)
    rollers = list(index.rollers[side]) if index.n_rollers else []
    rows_w = [*index.wheels[side], *rollers, index.idlers[side]]
    radius = np.array([data.road_wheels.radius] * len(index.wheels[side])
                      + [data.support_rollers.radius if rollers else 0.0] * len(rollers)
                      + [data.idler.radius])
    centres = proj(bodies.r[rows_w])
    rims = proj(bodies.r[rows_w] + rot[rows_w][:, :, 0] * radius[:, None])
    ax.add_collection(EllipseCollection(
        2.0 * radius, 2.0 * radius, 0.0, units="xy", offsets=centres,
        offset_transform=ax.transData, facecolors=WHEEL_COLOUR, edgecolors="#39424a",
        linewidths=1.0, alpha=0.85, zorder=4))
    ax.add_collection(LineCollection(np.stack([centres, rims], axis=1), colors="#1f2429",
                                     lw=1.2, zorder=4.5))

    # sprocket: tooth profile at its current angle (body x axis in the sprocket plane)
    a_s = rot[index.sprockets[side]]
    x_ax = proj(bodies.r[index.sprockets[side]] + a_s[:, 0]) - spr
    angle = float(np.arctan2(x_ax[1], x_ax[0]))
    outline = _sprocket_outline(data, angle) + spr
    _shape(ax, Polygon(outline, fc="#9aa3ab", ec="#2b3036", lw=0.8, zorder=4))
    _shape(ax, plt.Circle(spr, data.sprocket.root_radius, fill=False, ls="--", lw=0.6,
                            ec="#2b3036", zorder=4.2))
    hubs = np.vstack([centres, spr])
    ax.plot(hubs[:, 0], hubs[:, 1], "o", ms=3, color="black", zorder=6)

    # the idler's tensioner line
    tdir = proj(bodies.r[index.idlers[side]] + g.tensioner_direction @ a_ch.T) - idl
    ax.annotate("", xy=idl + 0.35 * tdir, xytext=idl,
                arrowprops={"arrowstyle": "->", "color": "#2b3036", "lw": 0.8}, zorder=6)

    # the track on top of everything
    if pressure is None:
        ax.add_collection(PolyCollection(plates[..., :2], facecolors=LINK_COLOUR,
                                         edgecolors="black", lw=0.4, zorder=7))
    else:
        pc = PolyCollection(plates[..., :2], array=np.asarray(pressure) / 1e3, cmap="inferno",
                            edgecolors="black", lw=0.4, zorder=7)
        ax.add_collection(pc)
        if show_colorbar:
            plt.colorbar(pc, ax=ax, fraction=0.025, pad=0.01, label="ground pressure [kPa]")
    ax.add_collection(PolyCollection(horns[..., :2], facecolors=LINK_COLOUR,
                                     edgecolors="black", lw=0.3, zorder=7))
    d_pin = 2.0 * data.sprocket.pin_sleeve_radius
    ax.add_collection(EllipseCollection(
        d_pin, d_pin, 0.0, units="xy", offsets=pins[:, 0, :2], offset_transform=ax.transData,
        facecolors=PIN_COLOUR, edgecolors="black", linewidths=0.4, zorder=8))

    ax.set_xlim(s_lo, s_hi)
    ax.set_ylim(z_floor, roof + 0.15)
    ax.set_aspect("equal")
    ax.set_xlabel("distance along heading [m]")
    ax.set_ylabel("z [m]")
    ax.grid(True, lw=0.3, alpha=0.5)


def _figure(data: VehicleData, index: BodyIndex, snapshots: Sequence[BodyArrays],
            terrain: object | None, labels: Sequence[str] | None,
            pressures: Sequence[np.ndarray | None] | None, side: int, width_in: float,
            dpi: float, window: tuple[float, float] | None = None
            ) -> tuple[Figure, list[plt.Axes]]:
    first = snapshots[0]
    a0 = rotation_matrix(first.q[index.chassis])
    proj = _Projector(a0[:, 0], first.r[index.chassis].copy())
    n = len(snapshots)
    aspect = 0.42 if window is None else 0.75
    fig, axes = plt.subplots(n, 1, figsize=(width_in, aspect * width_in * n), dpi=dpi,
                             squeeze=False, layout="constrained")
    side_name = "left" if side == 0 else "right"
    for k, (ax, b) in enumerate(zip(axes[:, 0], snapshots, strict=True)):
        press = None if pressures is None else pressures[k]
        _draw(ax, data, index, b, terrain, proj, side, press, show_colorbar=True,
              window=window)
        if window is not None:          # a close-up: fit the height to the window
            _fit_height(ax, b, proj, window)
        title = f"{data.name}, {side_name} track ({index.n_links[side]} links)"
        if labels is not None:
            title += f" — {labels[k]}"
        ax.set_title(title, fontsize=10)
    return fig, list(axes[:, 0])


def _fit_height(ax: plt.Axes, bodies: BodyArrays, proj: _Projector,
                window: tuple[float, float]) -> None:
    pts = proj(bodies.r)
    inside = (pts[:, 0] > window[0]) & (pts[:, 0] < window[1])
    z = pts[inside, 1] if inside.any() else pts[:, 1]
    half = 0.5 * 0.75 * (window[1] - window[0])
    mid = 0.5 * (float(z.min()) + float(z.max()))
    ax.set_ylim(mid - half, mid + half)


def _pixel_maps(fig: Figure, axes: list[plt.Axes]) -> np.ndarray:
    """(s, z) -> pixel maps of the panels as last drawn (call right after saving)."""
    height = fig.canvas.get_width_height()[1]
    maps = []
    for ax in axes:
        t = ax.transData
        o = t.transform((0.0, 0.0))
        ex = t.transform((1.0, 0.0)) - o
        ez = t.transform((0.0, 1.0)) - o
        # display y grows upwards, image rows downwards
        maps.append([[ex[0], ez[0], o[0]], [-ex[1], -ez[1], height - o[1]]])
    return np.array(maps)


def side_view(data: VehicleData, index: BodyIndex,
              bodies: BodyArrays | Sequence[BodyArrays], terrain: object | None,
              path: str | Path, labels: Sequence[str] | None = None,
              pressures: Sequence[np.ndarray | None] | None = None, side: int = 0,
              width_in: float = 16.0, dpi: float = 150.0,
              window: tuple[float, float] | None = None) -> SideView:
    """Write a side view (one panel per snapshot) as a PNG.

    Parameters
    ----------
    data : VehicleData
        The vehicle.
    index : BodyIndex
        Row layout of ``bodies``.
    bodies : BodyArrays or sequence of BodyArrays
        One snapshot per panel (e.g. the states at the chosen times).
    terrain : Terrain or None
        Ground (``height(x, y)``); None = level ground at z = 0.
    path : str or Path
        PNG file to write (parent folders are created).
    labels : sequence of str, optional
        One label per snapshot (e.g. ``"t = 2.00 s"``).
    pressures : sequence of (ndarray or None), optional
        Ground pressure per link of the drawn side [Pa], per snapshot; colours the links.
    side : int
        0 = left track (seen from the left), 1 = right.
    width_in, dpi : float
        Figure width [in] and resolution [dots per inch].
    window : (float, float), optional
        Close-up: the range of the view abscissa to show [m] (e.g. around the sprocket).

    Returns
    -------
    SideView
        File, pixel size and the (s, z) -> pixel maps of the panels.
    """
    snaps = [bodies] if isinstance(bodies, BodyArrays) else list(bodies)
    if not snaps:
        raise ValueError("side_view needs at least one snapshot")
    for name, seq in (("labels", labels), ("pressures", pressures)):
        if seq is not None and len(seq) != len(snaps):
            raise ValueError(f"{name} has {len(seq)} entries for {len(snaps)} snapshots")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = _figure(data, index, snaps, terrain, labels, pressures, side, width_in, dpi,
                        window)
    fig.savefig(out, dpi=dpi)
    maps = _pixel_maps(fig, axes)
    size = fig.canvas.get_width_height()
    plt.close(fig)
    return SideView(path=out, size=(int(size[0]), int(size[1])), data_to_pixel=maps)


def animate(data: VehicleData, index: BodyIndex, snapshots: Sequence[BodyArrays],
            terrain: object | None, path: str | Path, labels: Sequence[str] | None = None,
            side: int = 0, fps: float = 10.0, width_in: float = 12.0,
            dpi: float = 80.0) -> Path:
    """Write an animated GIF of a run, one frame per snapshot, in a fixed view.

    Parameters
    ----------
    data, index, terrain, side
        As for :func:`side_view`.
    snapshots : sequence of BodyArrays
        States in time order. The window follows the chassis mass centre.
    path : str or Path
        GIF file to write.
    labels : sequence of str, optional
        One label per frame (e.g. the time).
    fps : float
        Frames per second of the GIF.
    width_in, dpi : float
        Frame width [in] and resolution.
    """
    snaps = list(snapshots)
    if not snaps:
        raise ValueError("animate needs at least one snapshot")
    if labels is not None and len(labels) != len(snaps):
        raise ValueError(f"labels has {len(labels)} entries for {len(snaps)} snapshots")
    a0 = rotation_matrix(snaps[0].q[index.chassis])
    proj = _Projector(a0[:, 0], snaps[0].r[index.chassis].copy())
    # a window of fixed size that follows the chassis mass centre
    rows = np.arange(index.links[side].start, index.links[side].stop)
    s0 = proj(snaps[0].r[rows])[:, 0]
    c0 = float(proj(snaps[0].r[index.chassis])[0])
    before, after = c0 - float(s0.min()) + 1.0, float(s0.max()) - c0 + 1.0
    # one figure for all frames with fixed margins (room for the title, tick labels and axis
    # labels): a layout solve per frame was half of a frame's time
    height_in = 0.42 * width_in
    fig, ax = plt.subplots(figsize=(width_in, height_in), dpi=dpi)
    fig.subplots_adjust(left=0.65 / width_in, right=1.0 - 0.15 / width_in,
                        bottom=0.55 / height_in, top=1.0 - 0.3 / height_in)
    # axis labels and title at fixed places in those margins: placing them clear of the tick
    # labels (bounding boxes of every tick label, each frame) was a third of a frame's time
    ax.xaxis.set_label_coords(0.5, -0.4 / (0.42 * width_in - 0.85))
    ax.yaxis.set_label_coords(-0.5 / (width_in - 0.8), 0.5)
    frames = []
    for k, b in enumerate(snaps):
        # the frame's artists go, the axes and their ticks stay (made once, not per frame)
        for artist in [*ax.lines, *ax.patches, *ax.collections, *ax.texts, *ax.artists]:
            artist.remove()
        c = float(proj(b.r[index.chassis])[0])
        _draw(ax, data, index, b, terrain, proj, side, None, show_colorbar=False,
              window=(c - before, c + after))
        if labels is not None:
            ax.set_title(labels[k], fontsize=10, y=1.0, pad=4.0)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    _write_gif(out, frames, fps)
    return out


def _write_gif(path: Path, frames: Sequence[np.ndarray], fps: float) -> None:
    """An animated GIF with one palette for all frames (RGB frames of equal size).

    The palette is the median cut of every eighth frame, and each frame takes the nearest
    palette colour without dithering: a run's frames share their colours (the same parts
    in the same paint), and a palette solved per frame was a quarter of the animation's time.
    """
    from PIL import Image

    sample = Image.fromarray(np.concatenate(list(frames[::8]), axis=0))
    palette = sample.quantize(colors=255, method=Image.Quantize.MEDIANCUT,
                              dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
              for f in frames]
    # duration per frame in milliseconds; loop=0: repeat for ever
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=round(1000.0 / fps), loop=0)
