"""Time the energy report end to end and print its headline statistics, for one or more solution files.

    python scripts/41_energy_study.py [--candidates 300] [--out /tmp/energy-study] [SOLUTION.json ...]

Default solutions: the paper's energy-optimal cycle and ours (models/solutions/gaik-energy.json, when
present). For each: the wall time of `energy-report --solution` (simulate, solutions side by side,
candidate study, figures, page) beside its CPU time, Spearman's rho and the share of misordered pairs per
candidate group, and where eq. (4)'s pick ranks by simulated energy; then the time section's cycle times and
the same statistics of eq. (5) (and ruckig's time) against the torque-limited time. Target: under
30 s for a few hundred candidates.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from pathlib import Path

from gaik_sim.cli.report import main as energy_report
from gaik_sim.model.robot import MODELS_DIR

DEFAULT_SOLUTIONS = ("paper-energy.json", "gaik-energy.json")


def study(solution: Path, out_dir: Path, candidates: int, seed: int = 0) -> dict:
    """Run energy-report on one solution; returns its wall and CPU time [s] and the report document."""
    started, cpu = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(io.StringIO()):  # the command's own verdict lines
        code = energy_report(
            [
                "--solution",
                str(solution),
                "--out",
                str(out_dir),
                "--candidates",
                str(candidates),
                "--seed",
                str(seed),
            ]
        )
    wall_s, cpu_s = time.perf_counter() - started, time.process_time() - cpu
    if code != 0:
        raise SystemExit(f"energy-report failed on {solution} (exit {code})")
    return {
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "doc": json.loads((out_dir / "report.json").read_text()),
    }


def format_study(name: str, wall_s: float, doc: dict, cpu_s: float | None = None) -> str:
    cpu = f" ({cpu_s:.1f} s CPU)" if cpu_s is not None else ""
    lines = [
        f"{name}: {wall_s:.1f} s wall{cpu} for {doc['settings']['candidates']} candidates; "
        f"eq. (4) {doc['energy']['total']['analytic_Ws']:.0f} W*s, drawn {doc['energy']['total']['drawn_Ws']:.0f} W*s"
    ]
    cand = doc.get("candidates") or {}
    for label, st in (cand.get("per_group") or {}).items():
        lo, hi = (float("nan") if v is None else v for v in st["spearman_interval_95"])
        lines.append(
            f"  {label:<32} n={st['n']:>4}  rho={st['spearman_rho']:+.2f} [{lo:+.2f}, {hi:+.2f}]  "
            f"misordered={st['discordant_pair_fraction']:.0%}  eq. (4) pick ranks {st['analytic_best_sim_rank']:>3} "
            f"(+{st['excess_over_sim_best']:.0%})"
        )
    tot = doc["time"]["cycle"]["total"]
    lines.append(
        f"  time: eq. (5) {tot['T_p2p_s']:.3f} s, ruckig {tot['ruckig_s']:.3f} s, torque-limited {tot['topp_s']:.3f} s"
    )
    ts = doc["time"].get("study") or {}
    for label, per in (ts.get("per_group") or {}).items():
        for model, st in per.items():
            lo, hi = (float("nan") if v is None else v for v in st["spearman_interval_95"])
            lines.append(
                f"  {label:<32} {model:<6} rho={st['spearman_rho']:+.2f} [{lo:+.2f}, {hi:+.2f}]  "
                f"misordered={st['discordant_pair_fraction']:.0%}  its fastest ranks "
                f"{st['analytic_best_sim_rank']:>3} by torque-limited time (+{100 * st['excess_over_sim_best']:.1f} %)"
            )
    lines += [f"  {line}" for line in doc["time"]["verdict"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("solutions", nargs="*", type=Path)
    p.add_argument("--candidates", type=int, default=300)
    p.add_argument(
        "--out", type=Path, default=None, help="where the reports go (default: a temporary folder)"
    )
    args = p.parse_args(argv)
    solutions = args.solutions or [
        MODELS_DIR / "solutions" / n
        for n in DEFAULT_SOLUTIONS
        if (MODELS_DIR / "solutions" / n).is_file()
    ]
    with tempfile.TemporaryDirectory(prefix="energy-study-") as tmp:
        root = args.out or Path(tmp)
        for sol in solutions:
            res = study(sol, root / sol.stem, args.candidates)
            print(format_study(sol.stem, res["wall_s"], res["doc"], res["cpu_s"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
