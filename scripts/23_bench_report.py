"""Benchmark `energy-report`: the nominal report and the report with `--uncertainty N`, each in a fresh process.

    python scripts/23_bench_report.py [--solution models/solutions/paper-energy.json] [--candidates 300]
        [--uncertainty 64] [--repeats 1] [--old PATH ...]

Runs `energy-report --solution S --out TMP` and the same with `--uncertainty N`, `--repeats` times each, in
subprocesses of this tree (PYTHONPATH set to it), and, with `--old PATH`, of another checkout side by side
(e.g. a `git worktree` of the commit before a change): the runs alternate between the trees so that both see
the same load. Prints per run the wall time, the CPU time of the command and its worker processes
(resource.getrusage of the children) and the 1-minute load average before it; then per tree the best wall
and CPU figures, the cost of a parameter set (the uncertainty run less the nominal run, over N) and whether
the trees wrote the same report.json, report.md and figures (byte for byte). Other jobs on the machine slow
every wall figure down: the load average says how much, the CPU figures what the report itself costs.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def run_report(tree: Path, solution: str, out: Path, extra: list[str]) -> dict:
    """One `energy-report` in a fresh process of `tree`: wall [s], CPU [s] (process and workers), load."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "gaik_sim.cli.report", "--solution", solution, "--out", str(out)]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(cmd + extra, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        raise SystemExit(
            f"{tree}: energy-report failed ({proc.returncode}):\n{proc.stderr[-2000:]}"
        )
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "load": load, "out": out}


def outputs(folder: Path) -> dict[str, bytes]:
    """The report's files (not the MCAP and summary, which simulate-cycle writes)."""
    return {
        p.name: p.read_bytes()
        for p in sorted(folder.iterdir())
        if p.suffix == ".png" or p.name in ("report.json", "report.md", "report.html")
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--solution", default="models/solutions/paper-energy.json")
    p.add_argument("--candidates", type=int, default=300)
    p.add_argument("--uncertainty", type=int, default=64, help="parameter sets (0: nominal only)")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument(
        "--old", action="append", default=[], help="another checkout to time side by side"
    )
    args = p.parse_args(argv)
    solution = str((HERE / args.solution).resolve())
    trees = [HERE] + [Path(t).resolve() for t in args.old]
    kinds = {"nominal": []}
    if args.uncertainty > 0:
        kinds[f"uncertainty {args.uncertainty}"] = ["--uncertainty", str(args.uncertainty)]
    results: dict[tuple[str, str], list[dict]] = {}
    print(
        f"energy-report --solution {args.solution} --candidates {args.candidates}, {os.cpu_count()} CPUs"
    )
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        for r in range(args.repeats):
            for kind, extra in kinds.items():
                for k, tree in enumerate(trees):
                    out = Path(tmp) / f"{kind.replace(' ', '-')}-{k}-{r}"
                    res = run_report(
                        tree, solution, out, ["--candidates", str(args.candidates), *extra]
                    )
                    results.setdefault((kind, str(tree)), []).append(res)
                    print(
                        f"  {kind:16s} {tree}: {res['wall_s']:6.2f} s wall, {res['cpu_s']:6.2f} s CPU "
                        f"(load {res['load']:.2f})",
                        flush=True,
                    )
        print("best of", args.repeats)
        for tree in trees:
            best = {
                kind: (
                    min(x["wall_s"] for x in results[(kind, str(tree))]),
                    min(x["cpu_s"] for x in results[(kind, str(tree))]),
                )
                for kind in kinds
            }
            for kind, (wall, cpu) in best.items():
                print(f"  {tree}: {kind:16s} {wall:6.2f} s wall, {cpu:6.2f} s CPU")
            if args.uncertainty > 0:
                (w0, c0), (w1, c1) = best["nominal"], best[f"uncertainty {args.uncertainty}"]
                print(
                    f"  {tree}: per parameter set {1e3 * (w1 - w0) / args.uncertainty:.0f} ms wall, "
                    f"{1e3 * (c1 - c0) / args.uncertainty:.0f} ms CPU (uncertainty run less nominal, "
                    f"over {args.uncertainty})"
                )
        same = True
        for kind in kinds:
            first = outputs(results[(kind, str(trees[0]))][0]["out"])
            runs = [res for tree in trees for res in results[(kind, str(tree))]]
            for res in runs[1:]:
                other = outputs(res["out"])
                diff = sorted(
                    n for n in first.keys() | other.keys() if first.get(n) != other.get(n)
                )
                if diff:
                    same = False
                    print(
                        f"  {kind}: {res['out'].name} differs from the first run in {', '.join(diff)}"
                    )
            if len(runs) > 1 and same:
                print(
                    f"  {kind}: the same report.json, report.md, report.html and figures in all {len(runs)} runs"
                )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
