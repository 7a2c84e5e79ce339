"""The report's figures: matplotlib drawn on `canvas` (its own Agg canvas, a measured layout, one draw, a PNG
without metadata, so equal inputs give equal bytes). Bars and markers are collections, one artist per series."""

from __future__ import annotations

import numpy as np

from .canvas import FIGURE_DPI, envelope, fit, grid, new_figure, save

__all__ = [
    "FIGURE_DPI",
    "plot_candidates",
    "plot_durations",
    "plot_electrical",
    "plot_energy",
    "plot_energy_cells",
    "plot_sensitivity",
    "plot_solutions",
    "plot_time_series",
]

_SERIES_COLORS = (
    "#4c72b0",
    "#dd8452",
    "#55a868",
    "#c44e52",
    "#8172b3",
    "#937860",
    "#da8bc3",
    "#8c8c8c",
)
_ENERGY_COLORS = {"analytic": "#8c8c8c", "drawn": "#c44e52", "net": "#4c72b0"}
_METER_COLOR = "#ccb974"
# Time series: at most this many runs of samples, each drawn as its lowest and highest (the panels are
# narrower in pixels).
_PLOT_COLUMNS = 1000
_MARKERS = ("*", "P", "X", "D", "^", "v", "s", "p", "h", "<", ">", "o")
_MARK_COLORS = (
    "#000000",
    "#c44e52",
    "#4c72b0",
    "#55a868",
    "#8172b3",
    "#dd8452",
    "#937860",
    "#da8bc3",
)
_MARK_SIZE = 70.0  # [pt^2]
_COLORBAR_IN, _COLORBAR_GAP_IN = 0.17, 0.45  # a colorbar's width and its gap to the map [in]


def _bars(ax, x, heights, width: float, color, *, bottom=0.0, label=None):
    """Bars centred at x like `Axes.bar`, as one PolyCollection (bars of no finite height left out);
    color: one colour name, or one per bar."""
    from matplotlib.collections import PolyCollection

    x, h = np.asarray(x, dtype=float), np.asarray(heights, dtype=float)
    b = np.broadcast_to(np.asarray(bottom, dtype=float), h.shape)
    ok = np.isfinite(h) & np.isfinite(x)
    colors = [color] * int(ok.sum()) if isinstance(color, str) else list(np.asarray(color)[ok])
    x, h, b = x[ok], h[ok], b[ok]
    lo, hi = x - width / 2, x + width / 2
    verts = np.stack([np.c_[lo, b], np.c_[lo, b + h], np.c_[hi, b + h], np.c_[hi, b]], axis=1)
    bars = PolyCollection(verts, facecolors=colors, edgecolors="none", linewidths=0, label=label)
    bars.sticky_edges.y.extend(np.unique(b).tolist())  # as Axes.bar: no margin below a bar's base
    ax.add_collection(bars)
    return bars


def _grouped_bars(
    ax, labels, series: dict[str, np.ndarray], colors: dict[str, str], scale: float = 1.0
) -> None:
    """Bars of each series side by side at every label."""
    x = np.arange(len(labels))
    width = 0.8 / len(series)
    for k, (name, values) in enumerate(series.items()):
        _bars(
            ax,
            x + (k - (len(series) - 1) / 2) * width,
            np.asarray(values, dtype=float) * scale,
            width,
            colors[name],
            label=name,
        )
    ax.set_xticks(x, labels)
    ax.axhline(0.0, color="black", lw=0.6)


def plot_energy(path, segment_labels, joint_names, analytic_Ws, drawn_Ws, net_Ws) -> None:
    """Grouped bars [kW*s]: per segment (top) and per joint over the cycle (bottom); arrays (N, 6)."""
    fig = new_figure(11, 7)
    panels = grid(fig, 2)
    (top,), (bottom,) = panels
    names = {"analytic": "eq. (4), analytic", "drawn": "simulated, drawn", "net": "simulated, net"}
    colors = {names[k]: c for k, c in _ENERGY_COLORS.items()}
    per = {
        "analytic": np.asarray(analytic_Ws),
        "drawn": np.asarray(drawn_Ws),
        "net": np.asarray(net_Ws),
    }
    _grouped_bars(
        top, segment_labels, {names[k]: v.sum(axis=1) for k, v in per.items()}, colors, 1e-3
    )
    top.set_ylabel("energy per segment [kW·s]")
    top.set_title("Per segment: eq. (4) against the simulated energy drawn (no recovery) and net")
    top.legend(loc="upper right", frameon=False)
    _grouped_bars(
        bottom, joint_names, {names[k]: v.sum(axis=0) for k, v in per.items()}, colors, 1e-3
    )
    bottom.set_ylabel("energy per cycle [kW·s]")
    bottom.set_title("Per joint, whole cycle")
    fit(fig, panels)
    save(fig, path)


def _heat_map(fig, values, vmin: float, vmax: float, label: str):
    """The panel and its colorbar (a fixed-width column on the right) for a heat map of `values`."""
    ax, cax = fig.add_subplot(), fig.add_axes((0.9, 0.1, 0.02, 0.8))  # placed by `fit`
    im = ax.imshow(values, cmap="RdBu_r", vmin=vmin, vmax=vmax, aspect="auto")
    ax.grid(False)
    fig.colorbar(im, cax=cax, label=label)
    return ax, [[ax, cax]]


def plot_energy_cells(path, segment_labels, joint_names, analytic_Ws, drawn_Ws) -> None:
    """Heat map per segment and joint of simulated energy drawn minus eq. (4) [kW*s], values written in the cells."""
    diff = (np.asarray(drawn_Ws) - np.asarray(analytic_Ws)).T * 1e-3  # (6, N)
    lim = max(float(np.abs(diff).max()), 1e-3)
    fig = new_figure(11, 3.8)
    ax, panels = _heat_map(fig, diff, -lim, lim, "drawn - eq. (4) [kW·s]")
    ax.set_xticks(np.arange(len(segment_labels)), segment_labels)
    ax.set_yticks(np.arange(len(joint_names)), joint_names)
    for (i, j), v in np.ndenumerate(diff):
        text = f"{v:+.2f}" if abs(v) >= 0.005 else "0"
        ax.text(
            j,
            i,
            text,
            ha="center",
            va="center",
            fontsize=8,
            color="white" if abs(v) > 0.6 * lim else "black",
            clip_on=True,  # inside the map anyway; clipped texts are left out of the layout's measure
        )
    fit(fig, panels, fixed={1: _COLORBAR_IN}, gaps={1: _COLORBAR_GAP_IN})
    save(fig, path)


def plot_time_series(path, trace, joint_names) -> None:
    """Joint angle [deg], velocity [deg/s], torque [kN*m] and power [kW] over the cycle, arrivals marked."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    panels = (
        ("angle [deg]", np.degrees(trace.q_rad)),
        ("velocity [deg/s]", np.degrees(trace.qd_rad_s)),
        ("torque [kN·m]", trace.torque_Nm * 1e-3),
        ("power [kW]", trace.power_W * 1e-3),
    )
    fig = new_figure(11, 10)
    axes = grid(fig, len(panels), sharex=True)
    marks = np.r_[trace.arrival_s, trace.segment_end_s[-1]]
    colors = _SERIES_COLORS[: len(joint_names)]
    for (ax,), (label, values) in zip(axes, panels, strict=False):
        ts, vs = envelope(trace.time_s, values[:, : len(joint_names)], _PLOT_COLUMNS)
        ax.add_collection(
            LineCollection(
                [np.c_[t, v] for t, v in zip(ts, vs, strict=True)], colors=colors, lw=1.0
            )
        )
        ax.vlines(
            marks,
            0,
            1,
            transform=ax.get_xaxis_transform(),
            colors="black",
            lw=0.5,
            ls="--",
            alpha=0.6,
        )
        ax.set_ylabel(label)
    top = axes[0][0]
    n = trace.arrival_s.size
    for k, ta in enumerate(marks):
        top.text(
            ta,
            1.0,
            f"P{k % n + 1}",
            transform=top.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    handles = [Line2D([], [], lw=1.0, color=c) for c in colors]
    top.legend(handles, joint_names, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    axes[-1][0].set_xlabel("time [s] (dashed: tool due at the operating point)")
    fit(fig, axes)
    save(fig, path)


def plot_durations(path, segment_labels, analytic_s, ruckig_s, topp_s=None) -> None:
    """Per segment: the paper's T_p2p (eq. 5) beside the ruckig duration [s] and, given, the torque-limited one."""
    fig = new_figure(11, 3.6)
    panels = grid(fig, 1)
    ax = panels[0][0]
    series = {
        "T_p2p, eq. (5)": np.asarray(analytic_s),
        "ruckig, finite acceleration and jerk": np.asarray(ruckig_s),
    }
    if topp_s is not None:
        series["torque-limited (topp)"] = np.asarray(topp_s, dtype=float)
    _grouped_bars(
        ax,
        segment_labels,
        series,
        dict(zip(series, ("#8c8c8c", "#4c72b0", "#c44e52"), strict=False)),
    )
    ax.set_ylabel("segment duration [s]")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(series), frameon=False)
    fit(fig, panels)
    save(fig, path)


def _marks(ax, marks: dict[str, tuple[float, float]], scale: float):
    """The single cycles as one PathCollection of open markers, and their legend proxies."""
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D
    from matplotlib.markers import MarkerStyle
    from matplotlib.transforms import IdentityTransform

    shapes = [_MARKERS[k % len(_MARKERS)] for k in range(len(marks))]
    colors = [_MARK_COLORS[k % len(_MARK_COLORS)] for k in range(len(marks))]
    if marks:
        styles = [MarkerStyle(m) for m in shapes]
        ax.add_collection(
            PathCollection(
                [m.get_path().transformed(m.get_transform()) for m in styles],
                sizes=[_MARK_SIZE],
                offsets=np.array([[a * scale, d * scale] for a, d in marks.values()]),
                offset_transform=ax.transData,
                transform=IdentityTransform(),  # as Axes.scatter: marker paths in points, not data
                facecolors="white",
                edgecolors=colors,
                linewidths=1.5,
                zorder=5,
            )
        )
    return [
        Line2D(
            [],
            [],
            ls="none",
            marker=m,
            markersize=_MARK_SIZE**0.5,
            markerfacecolor="white",
            markeredgecolor=c,
            markeredgewidth=1.5,
        )
        for m, c in zip(shapes, colors, strict=True)
    ]


def plot_candidates(
    path,
    groups: dict[str, tuple[np.ndarray, np.ndarray]],
    marks: dict[str, tuple[float, float]],
    *,
    xlabel: str = "analytic energy, eq. (4) [kW·s]",
    ylabel: str = "simulated energy drawn [kW·s]",
    scale: float = 1e-3,
    zoom: str | None = None,
) -> None:
    """Scatter of a simulated figure against its analytic model per candidate group (by default energy drawn
    against eq. (4), [W*s] shown x `scale` as kW*s); `marks` labels single cycles. `zoom`: a group shown again
    alone in a second panel on its own scale (with the marks that fall inside it)."""
    fig = new_figure(10, 6) if zoom is None else new_figure(12, 5.6)
    panels = grid(fig, 1, 1 if zoom is None else 2)
    axes = panels[0]
    handles, labels = [], []
    for panel, ax in enumerate(axes):
        shown = groups if panel == 0 else {zoom: groups[zoom]}
        for k, (label, (analytic, drawn)) in enumerate(groups.items()):
            if label in shown:
                dots = ax.scatter(
                    np.asarray(analytic) * scale,
                    np.asarray(drawn) * scale,
                    s=10,
                    alpha=0.6,
                    color=_SERIES_COLORS[k],
                )
                if panel == 0:
                    handles.append(dots)
                    labels.append(label)
        if panel:
            x, y = (np.asarray(v, dtype=float) * scale for v in groups[zoom])
            if x.size:
                pad = lambda v: 0.05 * (v.max() - v.min()) + 1e-9  # noqa: E731
                ax.set_xlim(x.min() - pad(x), x.max() + pad(x))
                ax.set_ylim(y.min() - pad(y), y.max() + pad(y))
            ax.set_title(zoom)
        proxies = _marks(ax, marks, scale)
        if panel == 0:
            handles += proxies
            labels += list(marks)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    axes[-1].legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        frameon=False,
        fontsize=8,
    )
    fit(fig, panels)
    save(fig, path)


def plot_sensitivity(path, figure_labels, parameter_names, rho, moves) -> None:
    """Heat map of Spearman's rho (len(parameter_names), len(figure_labels)) of each parameter with each figure,
    written in the cells: in bold where `moves` (same shape, bool) names the parameter as moving the figure,
    else in grey."""
    rho = np.asarray(rho, dtype=float).reshape(len(parameter_names), len(figure_labels))
    fig = new_figure(11, 1.6 + 0.32 * max(len(parameter_names), 1))
    ax, panels = _heat_map(fig, rho, -1.0, 1.0, "Spearman's rho")
    ax.set_xticks(np.arange(len(figure_labels)), figure_labels, rotation=30, ha="right")
    ax.set_yticks(np.arange(len(parameter_names)), parameter_names)
    moves = np.asarray(moves, dtype=bool).reshape(rho.shape)
    for (i, j), v in np.ndenumerate(rho):
        color = ("white" if abs(v) > 0.6 else "black") if moves[i, j] else "#8c8c8c"
        ax.text(
            j,
            i,
            f"{v:+.2f}",
            ha="center",
            va="center",
            fontsize=7,
            color=color,
            fontweight="bold" if moves[i, j] else "normal",
            clip_on=True,
        )
    fit(fig, panels, fixed={1: _COLORBAR_IN}, gaps={1: _COLORBAR_GAP_IN})
    save(fig, path)


def plot_solutions(
    path, names, analytic_Ws, drawn_Ws, net_Ws, analytic_T_s, ruckig_T_s, meter_Ws=None
) -> None:
    """Side by side per solution: energy by both models [kW*s] (left; with `meter_Ws`, the electrical energy at
    the meter too) and cycle time by both [s] (right)."""
    fig = new_figure(11, 4.4)
    panels = grid(fig, 1, 2)
    left, right = panels[0]
    labels = list(names)
    energy = {
        "eq. (4), analytic": analytic_Ws,
        "simulated, drawn": drawn_Ws,
        "simulated, net": net_Ws,
    }
    colors = list(_ENERGY_COLORS.values())
    if meter_Ws is not None:
        energy["electrical, at the meter"] = meter_Ws
        colors.append(_METER_COLOR)
    _grouped_bars(left, labels, energy, dict(zip(energy, colors, strict=False)), 1e-3)
    left.set_ylabel("energy per cycle [kW·s]")
    left.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False, fontsize=8)
    times = {"T, eq. (5)": analytic_T_s, "ruckig": ruckig_T_s}
    _grouped_bars(right, labels, times, dict(zip(times, ("#8c8c8c", "#4c72b0"), strict=False)))
    right.set_ylabel("cycle time [s]")
    right.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False, fontsize=8)
    for ax in (left, right):
        for tick in ax.get_xticklabels():
            tick.set_rotation(35)
            tick.set_horizontalalignment("right")
    fit(fig, panels)
    save(fig, path)


_PART_COLORS = {
    "mechanical_net_Ws": _ENERGY_COLORS["net"],
    "gear_loss_Ws": "#937860",
    "copper_loss_Ws": "#dd8452",
    "drive_loss_Ws": "#8172b3",
    "dumped_Ws": "#da8bc3",
    "standby_Ws": "#55a868",
}
_PART_NAMES = {
    "mechanical_net_Ws": "mechanical, net",
    "gear_loss_Ws": "gear losses",
    "copper_loss_Ws": "copper losses",
    "drive_loss_Ws": "inverter losses",
    "dumped_Ws": "braking resistor",
    "standby_Ws": "cabinet standby",
}


def _stacked(ax, x, parts: dict[str, np.ndarray], width: float, scale: float) -> list:
    """Bars of `parts` stacked at x: positive parts upwards, negative ones downwards from zero; their artists."""
    up, down = np.zeros(len(x)), np.zeros(len(x))
    out = []
    for key, values in parts.items():
        v = np.asarray(values, dtype=float) * scale
        base = np.where(v >= 0, up, down)
        out.append(_bars(ax, x, v, width, _PART_COLORS[key], bottom=base, label=_PART_NAMES[key]))
        up, down = np.where(v >= 0, up + v, up), np.where(v < 0, down + v, down)
    return out


def plot_electrical(path, segment_labels, segments: list[dict], total: dict) -> None:
    """The energy at the meter [kW*s] by part, per segment (top; dots: the meter) and for the cycle beside
    eq. (4) and the mechanical energy drawn and net (bottom)."""
    fig = new_figure(11, 7.4)
    panels = grid(fig, 2)
    (top,), (bottom,) = panels
    x = np.arange(len(segment_labels))
    parts = _stacked(top, x, {k: [s[k] for s in segments] for k in _PART_COLORS}, 0.7, 1e-3)
    meter = top.scatter(
        x,
        [s["electrical_Ws"] * 1e-3 for s in segments],
        color="black",
        s=18,
        zorder=5,
        label="at the meter",
    )
    top.set_xticks(x, segment_labels)
    top.axhline(0.0, color="black", lw=0.6)
    top.set_ylabel("energy per segment [kW·s]")
    top.legend(
        handles=[meter, *parts],
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        frameon=False,
        fontsize=8,
    )
    labels = ("eq. (4)", "mechanical, drawn", "mechanical, net", "electrical, at the meter")
    values = [total[k] * 1e-3 for k in ("analytic_Ws", "drawn_Ws", "net_Ws")]
    _bars(
        bottom,
        np.arange(3),
        values,
        0.6,
        [_ENERGY_COLORS[k] for k in ("analytic", "drawn", "net")],
    )
    _stacked(bottom, np.array([3.0]), {k: [total[k]] for k in _PART_COLORS}, 0.6, 1e-3)
    bottom.set_xticks(np.arange(4), labels)
    bottom.axhline(0.0, color="black", lw=0.6)
    bottom.set_ylabel("energy per cycle [kW·s]")
    fit(fig, panels, heights=(3, 2))
    save(fig, path)
