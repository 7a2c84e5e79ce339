"""The figures' canvas: the PNG writer gives Pillow's pixels back, the envelope keeps every peak, the measured
layout keeps every label inside the figure and off the tick labels, and a figure is the same bytes twice."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from gaik_sim.report.render.canvas import envelope, fit, grid, new_figure, png_bytes
from gaik_sim.report.render.figures import plot_energy, plot_sensitivity


def test_png_bytes_decode_to_the_same_pixels(rng):
    rgb = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    rgb[10:20] = 255  # runs of one colour, as in a figure
    data = png_bytes(rgb)
    with Image.open(io.BytesIO(data)) as im:
        assert im.mode == "RGB" and im.size == (53, 37)
        assert np.array_equal(np.asarray(im), rgb)
    assert png_bytes(rgb) == data


def test_envelope_keeps_every_column_extreme_and_both_ends(rng):
    t = np.linspace(0.0, 17.0, 17001)
    v = rng.normal(size=(t.size, 3)).cumsum(axis=0)
    v[12345, 1], v[777, 2] = 1e3, -1e3  # single-sample spikes a stride would skip
    ts, vs = envelope(t, v, 100)
    run = -(-t.size // 100)
    for j, (tj, vj) in enumerate(zip(ts, vs, strict=True)):
        assert tj.size <= 2 * 100 + 2 and np.all(np.diff(tj) > 0)
        assert (tj[0], tj[-1]) == (t[0], t[-1])
        for a in range(0, t.size, run):  # each run's lowest and highest sample is kept
            col = v[a : a + run, j]
            kept = vj[(tj >= t[a]) & (tj <= t[min(a + run, t.size) - 1])]
            assert kept.max() == col.max() and kept.min() == col.min()
    short_t, short_v = envelope(t[:50], v[:50], 100)
    assert all(np.array_equal(x, t[:50]) for x in short_t)
    assert np.array_equal(short_v[1], v[:50, 1])


@pytest.mark.parametrize("scale", [1.0, 1e5])
def test_fit_keeps_labels_inside_the_figure_and_off_the_tick_labels(scale):
    fig = new_figure(8, 5)
    panels = grid(fig, 2, 2)
    for k, ax in enumerate(a for row in panels for a in row):
        ax.plot(
            [0, 1, 2], np.array([-3, 7, 2]) * scale * (k + 1), label="a rather long series name"
        )
        ax.set_ylabel("a y label [kW·s]")
        ax.set_xlabel("an x label")
        ax.set_title("a title")
    panels[0][1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fit(fig, panels)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    box = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)
    assert box.x0 >= -0.5 and box.y0 >= -0.5 and box.x1 <= W + 0.5 and box.y1 <= H + 0.5
    for ax in (a for row in panels for a in row):
        drawn = {
            axis: [
                t.get_window_extent(renderer)
                for t, at in zip(axis.get_ticklabels(), axis.get_ticklocs(), strict=True)
                if min(axis.get_view_interval()) <= at <= max(axis.get_view_interval())
            ]
            for axis in (ax.xaxis, ax.yaxis)
        }
        label = ax.yaxis.label.get_window_extent(renderer)
        assert drawn[ax.yaxis] and all(label.x1 <= t.x0 for t in drawn[ax.yaxis])
        label = ax.xaxis.label.get_window_extent(renderer)
        assert drawn[ax.xaxis] and all(label.y1 <= t.y0 for t in drawn[ax.xaxis])


def test_a_figure_is_the_same_bytes_twice(tmp_path):
    a = np.arange(12.0).reshape(2, 6) * 100.0
    for name in ("one.png", "two.png"):
        plot_energy(tmp_path / name, ["P1->P2", "P2->P1"], list("abcdef"), a, a / 2, a / 3)
    assert (tmp_path / "one.png").read_bytes() == (tmp_path / "two.png").read_bytes()
    plot_sensitivity(
        tmp_path / "s.png",
        ["E", "T"],
        ["mass 1", "friction 2"],
        [[0.9, -0.1], [0.2, 0.5]],
        [[1, 0], [0, 1]],
    )
    with Image.open(tmp_path / "s.png") as im:
        assert im.size == (1100, int(100 * (1.6 + 0.32 * 2)))
