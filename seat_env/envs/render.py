"""``rgb_array`` frames of a seat task: a schematic of the truck and seat, and a live error trace.

:class:`FrameRenderer` is what :meth:`SeatEnv.render` draws with: each env builds one at its first
frame, with its matplotlib figure (Agg backend, imported lazily, so the core package does not
need matplotlib; install the ``plot`` extra) and every artist of the frame, and then only moves
and relabels those artists per frame (``set_data``, ``set_xy``, ``set_text``, axis limits) before
``canvas.draw``. A frame depends only on the state it shows: one drawn after many others equals,
pixel for pixel, the one a fresh renderer draws (:func:`render_frame`) for the same state.

Left panel, the schematic (a rear view):

* truck tasks: the road under the left and right tires, the dual tires and the axle, the
  suspension springs, the cab floor (sprung mass, with its roll), and the seat box at the
  lateral offset ``a₁``, on the actuator between the floor and the seat. Vertical
  displacements and roll angles are drawn magnified (the gain is printed in the panel);
* seat-only task: the prescribed cab-floor motion ``x_s`` and the seat box at ``x_h`` on the
  force actuator, to scale.

The desired seat height ``x_hd`` is a dashed marker beside the seat box; numeric readouts of
``t``, ``x_h``, ``x_hd``, the tracking error, the actuator force and the stroke are printed.
Displacements beyond :data:`DRAW_LIMIT_M` (roll beyond :data:`DRAW_LIMIT_RAD`) are drawn at
that bound with an "off scale" note, and the error trace's axis is capped likewise, so any
finite state renders (the printed readouts stay the true values).

Right panel: the tracking error ``x_h − x_hd`` (mm) over the last :data:`TRACE_WINDOW` seconds,
with the actuator force (kN) on a second axis.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ..dynamics.truck import TRUCK_OUTPUT_NAMES

__all__ = ["FrameRenderer", "render_frame", "FRAME_SIZE", "TRACE_WINDOW", "DRAW_LIMIT_M", "DRAW_LIMIT_RAD"]

#: Frame size (width, height) in pixels.
FRAME_SIZE = (960, 480)
#: Seconds of tracking error shown in the trace.
TRACE_WINDOW = 2.0
#: Magnification of vertical displacements and roll angles in the truck schematic.
TRUCK_GAIN = 5.0
_DPI = 100
_FLOOR_POS = TRUCK_OUTPUT_NAMES.index("floor_pos")
_FORCE = TRUCK_OUTPUT_NAMES.index("actuator_force")

#: Largest displacement (m) and roll angle (rad) drawn; a state beyond them (an episode that
#: ended non-physical) is drawn at the bound and the panel says so.
DRAW_LIMIT_M = 0.4
DRAW_LIMIT_RAD = 0.1


def _drawable(values: Sequence[float], limit: float) -> tuple[list[float], bool]:
    """``values`` clamped to ``±limit`` (NaN drawn as 0), and whether any was clamped."""
    out = [min(max(float(v), -limit), limit) if v == v else 0.0 for v in values]
    return out, any(o != float(v) for o, v in zip(out, values))


def _off_scale(ax):
    return ax.text(0.99, 0.99, "off scale: drawn at the panel's bound", transform=ax.transAxes, ha="right",
                   va="top", fontsize=8, color="tab:red", zorder=10, visible=False)


def _corners(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> list[tuple[float, float]]:
    """Corners of a w×h rectangle centred on (cx, cy) rotated by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    pts = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return [(cx + c * x - s * y, cy + s * x + c * y) for x, y in pts]


def _rect(ax, **kw):
    """A rectangle patch, placed per frame with ``set_xy(_corners(...))``."""
    from matplotlib.patches import Polygon

    return ax.add_patch(Polygon(_corners(0.0, 0.0, 1.0, 1.0), closed=True, **kw))


def _spring_xy(x: float, y0: float, y1: float, width: float = 0.06, coils: int = 5):
    """A zig-zag spring from (x, y0) to (x, y1)."""
    n = 2 * coils
    ys = np.linspace(y0, y1, n + 3)
    xs = np.full_like(ys, x)
    xs[2:-2:2] += width / 2
    xs[3:-2:2] -= width / 2
    return xs, ys


def _band_verts(x: Sequence[float], lo: Sequence[float], hi: Sequence[float]) -> np.ndarray:
    """The outline of the band between ``lo`` and ``hi`` over ``x``, in ``fill_between(x, lo, hi)``'s order."""
    x, lo, hi = (np.asarray(v, dtype=float) for v in (x, lo, hi))
    return np.concatenate([[(x[0], hi[0])], np.column_stack([x, lo]), [(x[-1], hi[-1])],
                           np.column_stack([x[::-1], hi[::-1]])])


class _Actuator:
    """A cylinder on the floor with its rod up to the seat, coloured by |force|, and a force arrow."""

    def __init__(self, ax):
        from matplotlib import colormaps

        self._cmap = colormaps["Reds"]
        self.body = _rect(ax, edgecolor="k", lw=1.0, zorder=3)
        (self.rod,) = ax.plot([], [], color="0.25", lw=3, solid_capstyle="butt", zorder=3)
        self.arrow = ax.annotate("", xy=(0.0, 0.0), xytext=(0.0, 0.0),
                                 arrowprops=dict(arrowstyle="-|>", color="crimson", lw=1.5), zorder=4)

    def update(self, x: float, y0: float, y1: float, width: float, force: float, force_limit: float) -> None:
        frac = min(abs(force) / force_limit, 1.0) if force_limit > 0 else 0.0
        body = 0.55 * (y1 - y0)
        self.body.set_xy(_corners(x, y0 + body / 2, width, body))
        self.body.set_facecolor(self._cmap(0.25 + 0.7 * frac))
        self.rod.set_data([x, x], [y0 + body, y1])
        arrow = 0.12 * math.copysign(1.0, force) * frac
        self.arrow.set_visible(abs(arrow) > 1e-3)
        self.arrow.xy = (x + width, y1 + arrow)
        self.arrow.set_position((x + width, y1))


class _SeatShape(NamedTuple):
    """Drawn sizes (m) of a seat, across from its centre line."""

    width: float
    height: float
    back_dx: float  # backrest centre
    back_width: float
    back_height: float
    actuator_dx: float  # actuator at −dx, spring at +dx
    actuator_width: float
    marker: tuple[float, float, float]  # x_hd marker from, to, and its label's right end


class _Seat:
    """The seat box and backrest on its actuator and spring, with the x_hd marker."""

    def __init__(self, ax, shape: _SeatShape):
        self.shape = shape
        self.actuator = _Actuator(ax)
        (self.spring,) = ax.plot([], [], color="0.2", lw=1.2, zorder=3)
        self.box = _rect(ax, edgecolor="k", lw=1.2, zorder=4, alpha=0.85)
        self.back = _rect(ax, edgecolor="k", lw=1.2, zorder=4, alpha=0.85)
        self.label = ax.text(0.0, 0.0, "seat", ha="center", va="center", color="w", fontsize=9, zorder=5)
        (self.des,) = ax.plot([], [], "g--", lw=2, zorder=5)
        self.des_label = ax.text(0.0, 0.0, "x_hd", ha="right", va="center", color="g", fontsize=8, zorder=5)

    def update(self, x: float, floor_top: float, seat_y: float, colour: str, y_des: float, force: float,
               force_limit: float) -> None:
        sh = self.shape
        bottom = seat_y - sh.height / 2
        self.actuator.update(x - sh.actuator_dx, floor_top, bottom, sh.actuator_width, force, force_limit)
        self.spring.set_data(*_spring_xy(x + sh.actuator_dx, floor_top, bottom))
        self.box.set_xy(_corners(x, seat_y, sh.width, sh.height))
        self.back.set_xy(_corners(x + sh.back_dx, seat_y + sh.height / 2 + sh.back_height / 2, sh.back_width,
                                  sh.back_height))
        for patch in (self.box, self.back):
            patch.set_facecolor(colour)
        self.label.set_position((x, seat_y))
        m0, m1, m_label = sh.marker
        self.des.set_data([x + m0, x + m1], [y_des, y_des])
        self.des_label.set_position((x + m_label, y_des))


def _seat_colour(stroke: float, limit: float) -> str:
    r = abs(stroke) / limit if limit > 0 else 0.0
    return "tab:red" if r > 1.0 else ("tab:orange" if r > 0.8 else "tab:blue")


class _TruckPanel:
    """Rear view of the 5-DOF truck, magnified by TRUCK_GAIN."""

    R_TIRE = 0.28
    Y_AXLE, Y_FLOOR, SEAT_H = 0.0, 0.75, 0.22  # drawn rest heights (m) above the road
    Y_SEAT_REST = 1.35  # seat box centre at rest

    def __init__(self, ax):
        from matplotlib.patches import Circle

        self.ax = ax
        self.off = _off_scale(ax)
        self.road = ax.fill_between([0.0, 1.0], [0.0, 0.0], [1.0, 1.0], color="0.55", zorder=1)
        (self.road_line,) = ax.plot([], [], color="k", lw=1.5, zorder=1)
        self.road_l = ax.text(0.0, 0.0, "", ha="right", va="top", fontsize=8, color="w", zorder=2)
        self.road_r = ax.text(0.0, 0.0, "", ha="left", va="top", fontsize=8, color="w", zorder=2)
        self.tires = [(ax.add_patch(Circle((0.0, 0.0), self.R_TIRE, facecolor="0.15", edgecolor="k", zorder=2)),
                       ax.add_patch(Circle((0.0, 0.0), 0.09, facecolor="0.7", edgecolor="k", zorder=2)))
                      for _ in range(4)]
        self.axle = _rect(ax, facecolor="0.4", edgecolor="k", zorder=3)
        self.springs = [ax.plot([], [], color="0.2", lw=1.2, zorder=2)[0] for _ in range(2)]
        self.floor = _rect(ax, facecolor="0.8", edgecolor="k", zorder=3)
        self.floor_label = ax.text(0.0, 0.0, "cab floor", fontsize=8, va="center", zorder=4)
        self.seat = _Seat(ax, _SeatShape(0.5, self.SEAT_H, 0.2, 0.1, 0.36, 0.12, 0.1, (-0.45, -0.3, -0.47)))
        (self.x_h,) = ax.plot([], [], color="tab:blue", lw=2, zorder=5)
        self.x_h_label = ax.text(0.0, 0.0, "x_h", ha="left", va="center", color="tab:blue", fontsize=8, zorder=5)
        ax.text(0.0, -0.9, f"rear view; displacements and roll magnified x{TRUCK_GAIN:g}", ha="center",
                va="bottom", fontsize=8, color="w")
        ax.set_ylim(-0.95, 2.05)

    def update(self, sim, i: int, x_hd: float, force: float) -> None:
        g = TRUCK_GAIN
        s = sim.state[:, i]
        p = sim.true_params[i]
        tp, seat = p.truck, p.seat
        stroke_m = float(s[4]) - float(sim.out[_FLOOR_POS, i])  # x_h − floor_pos (floor under the seat)
        (z_l, z_r, x_u, x_s, x_h, stroke, x_hd), clamped = _drawable(
            (sim.knots[0, i], sim.knots[1, i], s[0], s[2], s[4], stroke_m, x_hd), DRAW_LIMIT_M)
        (th_u, th_s), clamped_roll = _drawable((s[1], s[3]), DRAW_LIMIT_RAD)
        self.off.set_visible(clamped or clamped_roll)
        a1, T, A, S = seat.lateral_offset, tp.tire_half_track, tp.dual_spacing, tp.suspension_half_track
        r_tire = self.R_TIRE

        # road: left track under y > 0, right under y < 0, linear between
        yl = T + A + 0.4
        xs = [-yl, -0.05, 0.05, yl]
        top = [g * z_r - r_tire, g * z_r - r_tire, g * z_l - r_tire, g * z_l - r_tire]
        self.road.set_verts([_band_verts(xs, [g * z_r - r_tire - 0.4] * 4, top)])
        self.road_line.set_data(xs, top)
        self.road_l.set_position((yl - 0.05, g * z_l - r_tire - 0.08))
        self.road_l.set_text(f"road L {1e3 * z_l:+.1f} mm")
        self.road_r.set_position((-yl + 0.05, g * z_r - r_tire - 0.08))
        self.road_r.set_text(f"road R {1e3 * z_r:+.1f} mm")

        # axle with dual tires (roll magnified)
        ang_u = g * th_u
        yc_u = self.Y_AXLE + g * x_u

        def on_axle(y: float) -> tuple[float, float]:
            return y * math.cos(ang_u), yc_u + y * math.sin(ang_u)

        for (tire, hub), y in zip(self.tires, (T + A, T, -T, -(T + A))):
            tire.set_center(on_axle(y))
            hub.set_center(on_axle(y))
        self.axle.set_xy(_corners(0.0, yc_u, 2 * (T + A), 0.08, ang_u))

        # cab floor (sprung mass, roll magnified)
        ang_s = g * th_s
        yc_s = self.Y_FLOOR + g * x_s

        def on_floor(y: float) -> tuple[float, float]:
            return y * math.cos(ang_s), yc_s + y * math.sin(ang_s)

        for spring, y in zip(self.springs, (S, -S)):
            bx, by = on_axle(y)
            tx, ty = on_floor(y)
            spring.set_data(*_spring_xy(0.5 * (bx + tx), by + 0.04, ty - 0.06))
        self.floor.set_xy(_corners(0.0, yc_s, 2 * (T + A) + 0.2, 0.12, ang_s))
        self.floor_label.set_position((-(T + A) + 0.05, yc_s - (T + A) * math.sin(ang_s)))

        # seat at lateral offset a1 on the floor; its height relative to the floor is the stroke
        fx, fy = on_floor(a1)
        floor_top = fy + 0.06
        seat_y = floor_top + (self.Y_SEAT_REST - self.Y_FLOOR - 0.06) + g * stroke
        # desired absolute seat height: seat rest height plus g·x_hd (the floor at rest)
        self.seat.update(fx, floor_top, seat_y, _seat_colour(stroke, sim.stroke_limit), self.Y_SEAT_REST + g * x_hd,
                         force, sim.force_limit)
        y_h = self.Y_SEAT_REST + g * x_h
        self.x_h.set_data([fx + 0.3, fx + 0.45], [y_h, y_h])
        self.x_h_label.set_position((fx + 0.47, y_h))
        self.ax.set_xlim(-yl, yl)


class _SeatOnlyPanel:
    """Seat on a prescribed moving floor, to scale."""

    SEAT_REST, SEAT_H = 0.45, 0.16

    def __init__(self, ax):
        self.ax = ax
        self.off = _off_scale(ax)
        self.floor = ax.fill_between([0.0, 1.0], [0.0, 0.0], [1.0, 1.0], color="0.7", edgecolor="k", zorder=2)
        self.floor_label = ax.text(0.0, 0.0, "", va="center", fontsize=8, zorder=3)
        (self.travel,) = ax.plot([], [], color="0.6", lw=1, zorder=1)
        self.travel_label = ax.text(0.0, 0.0, "", fontsize=7, va="center", color="0.4")
        self.seat = _Seat(ax, _SeatShape(0.45, self.SEAT_H, 0.18, 0.09, 0.26, 0.1, 0.08, (-0.42, -0.27, -0.44)))
        self.note = ax.text(0.0, 0.0, "seat on the prescribed floor motion (to scale)", ha="center", va="bottom",
                            fontsize=8, color="0.3")
        ax.set_xlim(-0.8, 0.8)

    def update(self, sim, i: int, x_hd: float, force: float) -> None:
        amp = float(sim.config.excitation_kwargs.get("amplitude", 0.3))
        (x_s, x_h, x_hd), clamped = _drawable((sim.knots[0, i], sim.state[0, i], x_hd), amp + DRAW_LIMIT_M)
        self.off.set_visible(clamped)
        seat_rest = self.SEAT_REST
        floor_y = x_s
        seat_y = seat_rest + x_h
        self.floor.set_verts([_band_verts([-0.8, 0.8], [floor_y - 0.06] * 2, [floor_y] * 2)])
        self.floor_label.set_position((-0.75, floor_y - 0.03))
        self.floor_label.set_text(f"cab floor x_s {1e3 * x_s:+.0f} mm")
        self.travel.set_data([0.55, 0.55], [-amp, amp])
        self.travel_label.set_position((0.57, amp))
        self.travel_label.set_text(f"floor ±{amp:g} m")
        self.seat.update(0.0, floor_y, seat_y, _seat_colour(x_h - x_s, sim.stroke_limit), seat_rest + x_hd, force,
                         sim.force_limit)
        lo = min(-amp, x_s) - 0.15
        hi = max(seat_rest + 0.4 + amp, seat_y + 0.45)
        self.ax.set_ylim(lo, hi)
        self.note.set_position((0.0, lo + 0.02))


class FrameRenderer:
    """The figure of one env's frames, built at the first call and updated per frame.

    Call it as ``renderer(sim, i, trace)`` (see :func:`render_frame`). It holds matplotlib
    objects, which are neither copied nor pickled: an env drops its renderer from its pickled
    state and builds a new one at its next frame.
    """

    def __init__(self) -> None:
        self._truck: bool | None = None  # the model the artists were built for; None: not built

    def _build(self, truck: bool) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(FRAME_SIZE[0] / _DPI, FRAME_SIZE[1] / _DPI), dpi=_DPI)
        self._canvas = FigureCanvasAgg(fig)
        ax_s = fig.add_axes((0.01, 0.02, 0.47, 0.96))
        ax_t = fig.add_axes((0.58, 0.14, 0.34, 0.76))
        ax_f = ax_t.twinx()
        self._ax_t, self._ax_f = ax_t, ax_f

        ax_s.set_aspect("equal", adjustable="box")
        ax_s.set_axis_off()
        self._panel = (_TruckPanel if truck else _SeatOnlyPanel)(ax_s)
        self._readout = ax_s.text(0.01, 0.99, "", transform=ax_s.transAxes, ha="left", va="top",
                                  family="monospace", fontsize=9,
                                  bbox=dict(boxstyle="round", facecolor="w", alpha=0.85), zorder=10)

        (self._force_line,) = ax_f.plot([], [], color="tab:orange", lw=1.0, alpha=0.7)
        (self._error_line,) = ax_t.plot([], [], color="tab:blue", lw=1.5)
        ax_t.axhline(0.0, color="0.5", lw=0.8)
        ax_t.set_xlabel("t (s)")
        ax_t.set_ylabel("tracking error x_h − x_hd (mm)", color="tab:blue")
        ax_f.yaxis.tick_right()
        ax_f.yaxis.set_label_position("right")
        ax_f.set_ylabel("actuator force (kN)", color="tab:orange")
        ax_t.tick_params(axis="y", colors="tab:blue")
        ax_f.tick_params(axis="y", colors="tab:orange")
        ax_t.grid(True, alpha=0.3)
        # y given: no tick labels above the trace, so this is where automatic placement puts the
        # title, without its layout pass every frame
        self._title = ax_t.set_title("", fontsize=10, y=1.0)
        self._truck = truck

    def __call__(self, sim, i: int, trace: Sequence[tuple[float, float, float]]) -> np.ndarray:
        if self._truck is not bool(sim.truck):
            self._build(bool(sim.truck))
        t = float(sim.t[i])
        x_hd = float(sim.reference.sample(np.array([t + sim.reference_shift[i]]))[0][0])
        x_h = float(sim.state[4 if sim.truck else 0, i])
        if sim.truck:
            force = float(sim.out[_FORCE, i])
            floor = float(sim.out[_FLOOR_POS, i])
        else:
            force = float(trace[-1][2]) if trace else 0.0
            floor = float(sim.knots[0, i])
        stroke = x_h - floor

        # ---- schematic
        self._panel.update(sim, i, x_hd, force)
        self._readout.set_text(f"t        {t:7.3f} s\n"
                               f"x_h      {1e3 * x_h:+7.1f} mm\n"
                               f"x_hd     {1e3 * x_hd:+7.1f} mm\n"
                               f"error    {1e3 * (x_h - x_hd):+7.1f} mm\n"
                               f"force    {force:+7.0f} N\n"
                               f"stroke   {1e3 * stroke:+7.1f} mm")

        # ---- trace of the last TRACE_WINDOW seconds
        t0 = max(0.0, t - TRACE_WINDOW)
        if trace:
            arr = np.asarray(trace[-int(TRACE_WINDOW / sim.dt) - 2:], dtype=float)
            arr = arr[arr[:, 0] >= t0 - 1e-12]
        else:
            arr = np.zeros((0, 3))
        f_lim = sim.force_limit / 1e3
        self._force_line.set_data(arr[:, 0], np.clip(arr[:, 2] / 1e3, -2 * f_lim, 2 * f_lim))
        self._error_line.set_data(arr[:, 0], np.clip(arr[:, 1], -DRAW_LIMIT_M, DRAW_LIMIT_M) * 1e3)
        self._ax_t.set_xlim(t0, t0 + TRACE_WINDOW)
        e_max = min(max(1.0, float(np.abs(arr[:, 1]).max()) * 1e3 * 1.1), 1e3 * DRAW_LIMIT_M) if len(arr) else 10.0
        self._ax_t.set_ylim(-e_max, e_max)
        self._ax_f.set_ylim(-1.1 * f_lim, 1.1 * f_lim)
        task = getattr(sim.config, "model", "")
        self._title.set_text(f"last {TRACE_WINDOW:g} s ({'truck' if task == 'truck' else 'seat-only'} model, "
                             f"{sim.config.excitation})")

        self._canvas.draw()
        return np.asarray(self._canvas.buffer_rgba())[:, :, :3].copy()


def render_frame(sim, i: int, trace: Sequence[tuple[float, float, float]]) -> np.ndarray:
    """An RGB frame ``(H, W, 3)`` uint8 of env ``i`` of ``sim`` (a :class:`SeatSimulation`), drawn fresh.

    ``trace`` is the episode so far as ``(t, tracking_error, actuator_force)`` tuples (SI);
    the last :data:`TRACE_WINDOW` seconds are plotted. This builds a new figure (about ten times
    the cost of a frame of a kept :class:`FrameRenderer`, which an env uses).
    """
    return FrameRenderer()(sim, i, trace)
