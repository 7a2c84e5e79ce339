"""The certified lower bound on eq. (4) energy (a committed `models/bounds/energy.json`, if present) and each
solution's distance from it, for the report's side-by-side table."""

from __future__ import annotations

from ...jobs.bound import BOUNDS_DIR, load_bound


def energy_bound(solutions: list[dict], path=None) -> dict | None:
    """{bound_Ws, best_known_Ws, gap, file, distance {label: (E - bound) / E}} of the committed energy bound, None
    without one."""
    path = BOUNDS_DIR / "energy.json" if path is None else path
    if not path.exists():
        return None
    doc = load_bound(path, "energy")
    bound = float(doc["bound"])
    return {
        "bound_Ws": bound,
        "best_known_Ws": float(doc["best_known"]["value"]),
        "gap": float(doc["gap"]),
        "file": f"models/bounds/{path.name}",
        "distance": {
            s["label"]: (s["E_analytic_Ws"] - bound) / s["E_analytic_Ws"] for s in solutions
        },
    }
