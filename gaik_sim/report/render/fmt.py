"""How the page writes numbers: energies in kW*s, torques, ratios, percentages, changes."""

from __future__ import annotations

import numpy as np

RATIO_FLOOR_WS = 5.0  # eq. (4) charges below this (printed as 0.00 kW*s): a ratio of near-zero figures means nothing


def kws(x: float) -> str:
    return f"{x / 1e3:.2f} kW·s"


def torque_text(x_Nm: float) -> str:
    return f"{x_Nm / 1e3:.1f} kN·m" if abs(x_Nm) >= 1e3 else f"{x_Nm:.0f} N·m"


def ratio_or_none(drawn: float, analytic: float) -> float | None:
    """drawn / analytic, None where eq. (4) charges (next to) nothing: under RATIO_FLOOR_WS [W*s]."""
    return drawn / analytic if analytic >= RATIO_FLOOR_WS else None


def fmt_ratio(r: float | None) -> str:
    return "-" if r is None else f"{r:.2f}"


def change_text(x: float, ref: float) -> str:
    """'1.4 % less' / '0.6 % more' / 'as much' for x against ref."""
    d = x / ref - 1.0 if ref else float("nan")
    if not np.isfinite(d) or abs(d) < 5e-4:
        return "as much"
    return f"{100 * abs(d):.1f} % {'less' if d < 0 else 'more'}"


def pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def num(x: float | None) -> str:
    """Two decimals, '-' for a missing value (None or NaN)."""
    return "-" if x is None or not np.isfinite(x) else f"{x:.2f}"
