"""The figures' canvas: a matplotlib Figure on its own Agg canvas (no pyplot, no backend switch), placed by one
measuring pass instead of constrained layout, drawn once and written as PNG by Pillow; matplotlib is imported
on the first figure, so commands that draw none never pay for it."""

from __future__ import annotations

import contextlib
import functools
import gc
import io

import numpy as np

from ...fileio import atomic_write_bytes

FIGURE_DPI = 100
# The blank border around the content and the gap between one panel's labels and the next [in]: about
# what constrained layout leaves, so the panels keep their sizes (and so their ticks).
PAD_IN = 3 / 72
GAP_IN = 0.14
_STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.titley": 1.0,  # a fixed title position: matplotlib's automatic one measures every x axis again
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    # Glyphs unhinted: some 15 % less time for the figures' many short texts, the same look to the eye.
    "text.hinting": "no_hinting",
}


@contextlib.contextmanager
def gc_frozen():
    """Draw with the heap that exists before frozen out of the garbage collector: the figures make enough
    objects to set off full collections, each of which would walk the report's whole heap (some 0.15 s
    each); their own garbage is still collected. A heap some other code froze is left as it is."""
    if gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


@functools.cache
def _matplotlib():
    """(Figure, FigureCanvasAgg), imported once."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return Figure, FigureCanvasAgg


def new_figure(width_in: float, height_in: float):
    """An empty figure of that size [in] on its own Agg canvas, in the report's style."""
    import matplotlib

    Figure, Canvas = _matplotlib()
    matplotlib.rcParams.update(_STYLE)
    fig = Figure(figsize=(width_in, height_in), dpi=FIGURE_DPI)
    Canvas(fig)
    return fig


def grid(fig, rows: int, cols: int = 1, *, sharex: bool = False) -> list[list]:
    """rows x cols axes (placed later by `fit`)."""
    axes = fig.subplots(rows, cols, squeeze=False, sharex=sharex)
    return [list(r) for r in axes]


def fit(
    fig, panels: list[list], *, heights=None, fixed: dict | None = None, gaps: dict | None = None
) -> None:
    """Place the panels (rows of axes, None for an empty cell) so that every label, title and legend just fits,
    with PAD_IN around and GAP_IN between them: each panel's extent beyond its frame measured once (again only
    if the new size moved the ticks), then the axis labels pinned where that measure put them.

    heights: the rows' height ratios (default equal); fixed: {column: width [in]} for columns of fixed width
    (a colorbar), the others share the rest equally; gaps: {column: gap before it [in]} instead of GAP_IN."""
    layout = dict(heights=heights, fixed=fixed or {}, gaps=gaps or {})
    _place(fig, panels, _guess(panels), **layout)
    renderer = fig.canvas.get_renderer()
    over = np.zeros((len(panels), len(panels[0]), 4))
    labels = {}
    todo = [(r, c) for r, row in enumerate(panels) for c, ax in enumerate(row) if ax is not None]
    for _ in range(2):
        ticks = {rc: _ticks(panels[rc[0]][rc[1]]) for rc in todo}
        for r, c in todo:
            over[r, c], labels[r, c] = _measure(panels[r][c], renderer)
        _place(fig, panels, over, **layout)
        todo = [rc for rc in todo if not _same(ticks[rc], _ticks(panels[rc[0]][rc[1]]))]
        if not todo:
            break
    for placed in labels.values():
        for axis, side, offset_px in placed:
            _pin(axis, side, offset_px)


def _ticks(ax) -> tuple:
    """The panel's major tick locations (they depend on its size)."""
    return ax.xaxis.get_majorticklocs(), ax.yaxis.get_majorticklocs()


def _same(a: tuple, b: tuple) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def _guess(panels) -> np.ndarray:
    """A first guess of the room beyond each frame [in] (rows, cols, 4), close enough that the measure at
    this size rarely finds other ticks than at the final size: panels without x tick labels (shared x) or
    below the first row without a title need little."""
    over = np.zeros((len(panels), len(panels[0]), 4))
    for r, row in enumerate(panels):
        for c, ax in enumerate(row):
            if ax is not None:
                labelled = ax.xaxis.get_tick_params().get("labelbottom", True)
                titled = r == 0 or bool(ax.get_title())
                over[r, c] = (0.6, 0.1, 0.35 if labelled else 0.05, 0.25 if titled else 0.05)
    return over


def _measure(ax, renderer):
    """(left, right, bottom, top beyond the panel's frame [in], [(axis, side, label offset from that side
    [px])] for its labelled axes)."""
    box, placed = _extent(ax, renderer)
    frame = ax.get_window_extent(renderer)
    edges = frame.x0 - box[0], box[2] - frame.x1, frame.y0 - box[1], box[3] - frame.y1
    return np.maximum(0.0, edges) / ax.get_figure().dpi, placed


def _extent(ax, renderer):
    """The panel's extent (x0, y0, x1, y1) [px] with its ticks, labels, titles, legends and unclipped texts,
    as constrained layout counts it (titles and axis labels only across their length), and its axis labels
    placed beside their tick labels as matplotlib would place them: [(axis, side, offset [px])]. Measured
    piece by piece so that the tick labels are measured once (matplotlib's own placement of an axis label
    and the spines' extents measure them again) and the spines, inside the tick labels, not at all."""
    frame = ax.get_window_extent(renderer)
    boxes = [frame.extents]
    placed = []
    for axis, k in ((ax.xaxis, 1), (ax.yaxis, 0)):
        if not axis.get_visible():
            continue
        label = axis.label
        shown = bool(label.get_visible() and label.get_text())
        # The tick labels alone: hidden and pinned, the label is neither measured nor placed by matplotlib.
        label.set_visible(False)
        axis.set_label_coords(0.5, 0.5)
        ticks = axis.get_tightbbox(renderer)
        ext = ticks.extents if ticks is not None else frame.extents
        boxes.append(ext)
        if not shown:
            continue
        side = axis.get_label_position()
        pad = axis.labelpad * renderer.points_to_pixels(1.0)
        lo, hi = (frame.x0, frame.x1) if k == 0 else (frame.y0, frame.y1)
        if side in ("left", "bottom"):
            offset = min(ext[k], lo) - pad - lo
        else:
            offset = max(ext[k + 2], hi) + pad - hi
        label.set_visible(True)
        _pin(axis, side, offset, frame)
        lb = label.get_window_extent(renderer).extents
        boxes.append(
            (lb[0], frame.y0, lb[2], frame.y1) if k == 0 else (frame.x0, lb[1], frame.x1, lb[3])
        )
        placed.append((axis, side, offset))
    if ax.title.get_visible() and ax.title.get_text():
        tb = ax.title.get_window_extent(renderer).extents
        boxes.append((frame.x0, tb[1], frame.x1, tb[3]))
    spines = set(ax.spines.values())
    for artist in ax.get_default_bbox_extra_artists():
        if artist not in spines:
            bb = artist.get_tightbbox(renderer)
            if bb is not None and np.isfinite(bb.extents).all() and (bb.width or bb.height):
                boxes.append(bb.extents)
    b = np.asarray(boxes)
    return (b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()), placed


def _pin(axis, side: str, offset_px: float, frame=None) -> None:
    """Fix an axis label `offset_px` from its side of the frame (in axes coordinates, so the draw does not
    measure the tick labels again to place it)."""
    box = frame if frame is not None else axis.axes.get_window_extent()
    if side in ("left", "right"):
        axis.set_label_coords((side == "right") + offset_px / box.width, 0.5)
    else:
        axis.set_label_coords(0.5, (side == "top") + offset_px / box.height)


def _place(fig, panels, over, *, heights, fixed: dict, gaps: dict) -> None:
    """Set every panel's position from the room `over` (rows, cols, 4) [in] its labels need beyond its frame."""
    n_rows, n_cols = len(panels), len(panels[0])
    left, right = over[:, :, 0].max(axis=0), over[:, :, 1].max(axis=0)
    bottom, top = over[:, :, 2].max(axis=1), over[:, :, 3].max(axis=1)
    W, H = fig.get_size_inches()
    gap = [0.0] + [gaps.get(c, GAP_IN) for c in range(1, n_cols)]
    free_w = W - 2 * PAD_IN - left.sum() - right.sum() - sum(gap) - sum(fixed.values())
    free_w = max(free_w, 0.1 * W)  # labels wider than the figure: cut off rather than no panel
    widths = [fixed.get(c, free_w / (n_cols - len(fixed))) for c in range(n_cols)]
    ratios = np.asarray(heights if heights is not None else [1.0] * n_rows, dtype=float)
    free_h = max(H - 2 * PAD_IN - bottom.sum() - top.sum() - GAP_IN * (n_rows - 1), 0.1 * H)
    rows_h = free_h * ratios / ratios.sum()
    y = H - PAD_IN
    for r, row in enumerate(panels):
        y -= top[r] + rows_h[r]
        x = PAD_IN
        for c, ax in enumerate(row):
            x += gap[c] + left[c]
            if ax is not None:
                ax.set_position([x / W, y / H, widths[c] / W, rows_h[r] / H])
            x += widths[c] + right[c]
        y -= bottom[r] + GAP_IN


def envelope(t: np.ndarray, values: np.ndarray, columns: int) -> tuple[list, list]:
    """Each series of `values` (T, K) against `t` (T,) with at most 2 * columns + 2 samples: the lowest and
    the highest sample of each of `columns` runs of samples (in time order) and both ends, so that no peak is
    lost where a plain stride would skip it. ([t per series], [values per series])."""
    t, values = np.asarray(t), np.asarray(values)
    n, k = values.shape
    if n <= 2 * columns + 2:
        return [t] * k, [values[:, j] for j in range(k)]
    run = -(-n // columns)
    m = -(-n // run)
    padded = np.concatenate([values, np.repeat(values[-1:], m * run - n, axis=0)])
    blocks = padded.reshape(m, run, k)
    start = np.arange(m)[:, None] * run
    lo = np.minimum(start + blocks.argmin(axis=1), n - 1)
    hi = np.minimum(start + blocks.argmax(axis=1), n - 1)
    keep = [np.unique(np.r_[0, lo[:, j], hi[:, j], n - 1]) for j in range(k)]
    return [t[i] for i in keep], [values[i, j] for j, i in enumerate(keep)]


def png_bytes(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of `rgb` (H, W, 3) by Pillow at its fastest setting (zlib level 1, no metadata, so
    equal pixels give equal bytes): the report's 8 figures in 217 against 320 ms for what matplotlib's save
    asks of Pillow (RGBA, level 6)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buffer, format="PNG", compress_level=1)
    return buffer.getvalue()


def save(fig, path) -> None:
    """Draw the figure once and write it as PNG (opaque: the white figure background leaves alpha at 255)."""
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    atomic_write_bytes(path, png_bytes(rgba[:, :, :3]))
