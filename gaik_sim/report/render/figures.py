"""The report's figures: matplotlib on the Agg backend, PNGs without version
metadata so equal inputs give equal bytes."""

from __future__ import annotations

import io

import numpy as np

from ...fileio import atomic_write_bytes

FIGURE_DPI = 100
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
_MAX_PLOT_SAMPLES = 4000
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


def _pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 9,
            "axes.titlesize": 10,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "svg.hashsalt": "gaik-sim",
        }
    )
    return plt


def _save(fig, path) -> None:
    """Write a figure as PNG without version metadata (byte-identical for equal inputs)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI, metadata={"Software": None})
    fig.clf()
    _pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _grouped_bars(
    ax, labels, series: dict[str, np.ndarray], colors: dict[str, str], scale: float = 1.0
) -> None:
    """Bars of each series side by side at every label."""
    x = np.arange(len(labels))
    width = 0.8 / len(series)
    for k, (name, values) in enumerate(series.items()):
        ax.bar(
            x + (k - (len(series) - 1) / 2) * width,
            np.asarray(values) * scale,
            width,
            label=name,
            color=colors[name],
        )
    ax.set_xticks(x, labels)
    ax.axhline(0.0, color="black", lw=0.6)


def plot_energy(path, segment_labels, joint_names, analytic_Ws, drawn_Ws, net_Ws) -> None:
    """Grouped bars [kW*s]: per segment (top) and per joint over the cycle (bottom); arrays (N, 6)."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 7), layout="constrained")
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
    _save(fig, path)


def plot_energy_cells(path, segment_labels, joint_names, analytic_Ws, drawn_Ws) -> None:
    """Heat map per segment and joint of simulated energy drawn minus eq. (4) [kW*s], values written in the cells."""
    plt = _pyplot()
    diff = (np.asarray(drawn_Ws) - np.asarray(analytic_Ws)).T * 1e-3  # (6, N)
    lim = max(float(np.abs(diff).max()), 1e-3)
    fig, ax = plt.subplots(figsize=(11, 3.8), layout="constrained")
    im = ax.imshow(diff, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_xticks(np.arange(len(segment_labels)), segment_labels)
    ax.set_yticks(np.arange(len(joint_names)), joint_names)
    ax.grid(False)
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
        )
    fig.colorbar(im, ax=ax, label="drawn - eq. (4) [kW·s]")
    _save(fig, path)


def plot_time_series(path, trace, joint_names) -> None:
    """Joint angle [deg], velocity [deg/s], torque [kN*m] and power [kW] over the cycle, arrivals marked."""
    plt = _pyplot()
    step = max(1, trace.n_samples // _MAX_PLOT_SAMPLES)
    t = trace.time_s[::step]
    panels = (
        ("angle [deg]", np.degrees(trace.q_rad[::step])),
        ("velocity [deg/s]", np.degrees(trace.qd_rad_s[::step])),
        ("torque [kN·m]", trace.torque_Nm[::step] * 1e-3),
        ("power [kW]", trace.power_W[::step] * 1e-3),
    )
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 10), sharex=True, layout="constrained")
    n = trace.arrival_s.size
    for ax, (label, values) in zip(axes, panels, strict=False):
        for j, name in enumerate(joint_names):
            ax.plot(t, values[:, j], lw=1.0, color=_SERIES_COLORS[j], label=name)
        for ta in np.r_[trace.arrival_s, trace.segment_end_s[-1]]:
            ax.axvline(ta, color="black", lw=0.5, ls="--", alpha=0.6)
        ax.set_ylabel(label)
    top = axes[0]
    for k, ta in enumerate(np.r_[trace.arrival_s, trace.segment_end_s[-1]]):
        top.annotate(
            f"P{k % n + 1}",
            (ta, 1.0),
            xycoords=("data", "axes fraction"),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    axes[-1].set_xlabel("time [s] (dashed: tool due at the operating point)")
    _save(fig, path)


def plot_durations(path, segment_labels, analytic_s, ruckig_s, topp_s=None) -> None:
    """Per segment: the paper's T_p2p (eq. 5) beside the ruckig duration [s] and, given, the torque-limited one."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 3.6), layout="constrained")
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
    _save(fig, path)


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
    plt = _pyplot()
    if zoom is None:
        fig, ax = plt.subplots(figsize=(10, 6), layout="constrained")
        axes = (ax,)
    else:
        fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), layout="constrained")
    for panel, ax in enumerate(axes):
        shown = groups if panel == 0 else {zoom: groups[zoom]}
        for k, (label, (analytic, drawn)) in enumerate(groups.items()):
            if label in shown:
                ax.scatter(
                    np.asarray(analytic) * scale,
                    np.asarray(drawn) * scale,
                    s=10,
                    alpha=0.6,
                    color=_SERIES_COLORS[k],
                    label=label if panel == 0 else None,
                )
        if panel:
            x, y = (np.asarray(v, dtype=float) * scale for v in groups[zoom])
            if x.size:
                pad = lambda v: 0.05 * (v.max() - v.min()) + 1e-9  # noqa: E731
                ax.set_xlim(x.min() - pad(x), x.max() + pad(x))
                ax.set_ylim(y.min() - pad(y), y.max() + pad(y))
            ax.set_title(zoom)
        for k, (label, (a, d)) in enumerate(marks.items()):
            ax.scatter(
                [a * scale],
                [d * scale],
                s=70,
                marker=_MARKERS[k % len(_MARKERS)],
                color="white",
                edgecolor=_MARK_COLORS[k % len(_MARK_COLORS)],
                linewidth=1.5,
                zorder=5,
                label=label if panel == 0 else None,
            )
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    axes[-1].legend(
        *axes[0].get_legend_handles_labels(),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        frameon=False,
        fontsize=8,
    )
    _save(fig, path)


def plot_sensitivity(path, figure_labels, parameter_names, rho, moves) -> None:
    """Heat map of Spearman's rho (len(parameter_names), len(figure_labels)) of each parameter with each figure,
    written in the cells: in bold where `moves` (same shape, bool) names the parameter as moving the figure,
    else in grey."""
    plt = _pyplot()
    rho = np.asarray(rho, dtype=float).reshape(len(parameter_names), len(figure_labels))
    fig, ax = plt.subplots(
        figsize=(11, 1.6 + 0.32 * max(len(parameter_names), 1)), layout="constrained"
    )
    im = ax.imshow(rho, cmap="RdBu_r", vmin=-1.0, vmax=1.0, aspect="auto")
    ax.set_xticks(np.arange(len(figure_labels)), figure_labels, rotation=30, ha="right")
    ax.set_yticks(np.arange(len(parameter_names)), parameter_names)
    ax.grid(False)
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
        )
    fig.colorbar(im, ax=ax, label="Spearman's rho")
    _save(fig, path)


def plot_solutions(
    path, names, analytic_Ws, drawn_Ws, net_Ws, analytic_T_s, ruckig_T_s, meter_Ws=None
) -> None:
    """Side by side per solution: energy by both models [kW*s] (left; with `meter_Ws`, the electrical energy at
    the meter too) and cycle time by both [s] (right)."""
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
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
    _save(fig, path)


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


def _stacked(ax, x, parts: dict[str, np.ndarray], width: float, scale: float) -> None:
    """Bars of `parts` stacked at x: positive parts upwards, negative ones downwards from zero."""
    up, down = np.zeros(len(x)), np.zeros(len(x))
    for key, values in parts.items():
        v = np.asarray(values, dtype=float) * scale
        base = np.where(v >= 0, up, down)
        ax.bar(x, v, width, bottom=base, color=_PART_COLORS[key], label=_PART_NAMES[key])
        up, down = np.where(v >= 0, up + v, up), np.where(v < 0, down + v, down)


def plot_electrical(path, segment_labels, segments: list[dict], total: dict) -> None:
    """The energy at the meter [kW*s] by part, per segment (top; dots: the meter) and for the cycle beside
    eq. (4) and the mechanical energy drawn and net (bottom)."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(11, 7.4), layout="constrained", height_ratios=(3, 2)
    )
    x = np.arange(len(segment_labels))
    _stacked(top, x, {k: [s[k] for s in segments] for k in _PART_COLORS}, 0.7, 1e-3)
    top.scatter(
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
    top.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False, fontsize=8)
    labels = ("eq. (4)", "mechanical, drawn", "mechanical, net", "electrical, at the meter")
    values = [total[k] * 1e-3 for k in ("analytic_Ws", "drawn_Ws", "net_Ws")]
    bottom.bar(
        np.arange(3), values, 0.6, color=[_ENERGY_COLORS[k] for k in ("analytic", "drawn", "net")]
    )
    _stacked(bottom, np.array([3.0]), {k: [total[k]] for k in _PART_COLORS}, 0.6, 1e-3)
    bottom.set_xticks(np.arange(4), labels)
    bottom.axhline(0.0, color="black", lw=0.6)
    bottom.set_ylabel("energy per cycle [kW·s]")
    _save(fig, path)
