"""Whole-command speed of the paper's GA: `optimize-cycle --formulation paper` timed from outside, imports,
JIT cache loading and output writing included; optionally against another source tree.

    python scripts/15_bench_ga_command.py [--old PATH] [--generations 20000] [--seed 3] [--repeats 2]
                                          [--threads 2 1] [--cold] [--parts 3000]

Runs `python -m gaik_sim.cli.optimize --formulation paper --objective time --generations N --seed S`
with PYTHONPATH set to this tree (and to --old, runs alternating), once per repeat and NUMBA_NUM_THREADS
value, and prints per tree and thread count the best of the repeats: generations / wall time of the whole
process [1/s], its wall and CPU time [s], with the load average before the runs. --cold first runs each
tree once with an empty numba cache (NUMBA_CACHE_DIR in a temporary folder: every kernel compiled), shown
apart. The last lines say whether every best.json (this tree's, --old's, every thread count) has the same
bytes. --parts N: instead, where a generation of this tree goes, in this process (N generations after
200 of warm-up): ask (selection, crossover, mutation and their draws), evaluate (the fitness kernel and
FF), tell (reinsertion), a whole step of one generation, and the driver's steps of many (batches,
`search.ga_batch`) [ms per generation]. Nothing is written outside a temporary folder.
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


def run_command(
    tree: Path, out: Path, generations: int, seed: int, threads: int | None, cache: Path | None
) -> dict:
    """One optimize-cycle process on `tree`: wall and CPU time [s] (CPU: user + system of the child)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    if threads is not None:
        env["NUMBA_NUM_THREADS"] = str(threads)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    argv = [sys.executable, "-m", "gaik_sim.cli.optimize", "--formulation", "paper"]
    argv += ["--objective", "time", "--generations", str(generations), "--seed", str(seed)]
    argv += ["--out", str(out), "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, cwd=tree, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return {"wall_s": wall, "cpu_s": cpu, "rate": generations / wall, "bytes": out.read_bytes()}


def parts(generations: int, seed: int) -> dict:
    """ms per generation of ask, evaluate, tell and the whole step, of this tree (imported from it)."""
    sys.path.insert(0, str(HERE))
    from gaik_sim.jobs.settings import RunSettings, build_search
    from gaik_sim.model.points import load_points
    from gaik_sim.model.robot_file import load_robot

    problem, search = build_search(
        load_robot(), load_points(), RunSettings("time", "paper", seed=seed)
    )
    ga = search.ga
    for _ in range(200):
        search.step()
    spent = {"ask": 0.0, "evaluate": 0.0, "tell": 0.0}
    clock = time.perf_counter
    for _ in range(generations):
        t0 = clock()
        x = ga.ask()
        t1 = clock()
        f = problem.evaluate(x)
        t2 = clock()
        ga.tell(f)
        t3 = clock()
        spent["ask"] += t1 - t0
        spent["evaluate"] += t2 - t1
        spent["tell"] += t3 - t2
    t0, c0 = clock(), time.process_time()
    for _ in range(generations):
        search.step()
    spent["step"], spent["step_cpu"] = clock() - t0, time.process_time() - c0
    for _ in range(8):  # warm-up: loading, the thread choice's first calls
        search.step(25)
    end = search.generation + generations
    t0, c0 = clock(), time.process_time()
    while search.generation < end:
        search.step(end - search.generation)
    spent["batch"], spent["batch_cpu"] = clock() - t0, time.process_time() - c0
    return {k: v / generations * 1e3 for k, v in spent.items()}


def fmt(row: dict) -> str:
    return f"{row['rate']:7.0f} generations/s  (wall {row['wall_s']:6.2f} s, CPU {row['cpu_s']:6.2f} s)"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, help="another source tree to time side by side")
    ap.add_argument("--generations", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=[None],
        help="NUMBA_NUM_THREADS values (default: the environment's)",
    )
    ap.add_argument("--cold", action="store_true", help="also time a run with an empty numba cache")
    ap.add_argument(
        "--parts", type=int, metavar="N", help="time the parts of N generations instead"
    )
    args = ap.parse_args(argv)
    if args.parts:
        load = os.getloadavg()
        row = parts(args.parts, args.seed)
        print(
            f"ms per generation ({args.parts} generations, load average {load[0]:.2f}): "
            f"ask {row['ask']:.4f}, evaluate {row['evaluate']:.4f}, tell {row['tell']:.4f}; "
            f"a step of one generation {row['step']:.4f} (CPU {row['step_cpu']:.4f}); "
            f"the driver's batched steps {row['batch']:.4f} (CPU {row['batch_cpu']:.4f})"
        )
        return row
    trees = {"this": HERE} | ({"old": args.old.resolve()} if args.old else {})
    results: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench-ga-") as tmp:
        tmp = Path(tmp)
        load = os.getloadavg()
        print(
            f"{args.generations} generations, seed {args.seed}, best of {args.repeats}; "
            f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {os.cpu_count()} cores",
            flush=True,
        )
        if args.cold:
            for name, tree in trees.items():
                cache = tmp / f"cache-{name}"
                out = tmp / f"cold-{name}" / "best.json"
                row = run_command(tree, out, args.generations, args.seed, args.threads[0], cache)
                results[(name, "cold")] = row
                print(f"  {name:<4} empty numba cache: {fmt(row)}", flush=True)
        for threads in args.threads:
            for i in range(args.repeats):
                for name, tree in trees.items():  # alternating: both see the same load
                    out = tmp / f"{name}-t{threads}-{i}" / "best.json"
                    row = run_command(tree, out, args.generations, args.seed, threads, None)
                    results.setdefault((name, threads), []).append(row)
            for name in trees:
                best = max(results[(name, threads)], key=lambda r: r["rate"])
                label = "env" if threads is None else threads
                print(f"  {name:<4} threads {label}: {fmt(best)}", flush=True)
        load = os.getloadavg()
        print(f"load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    outputs = {key: [r["bytes"] for r in rows] for key, rows in results.items() if key[1] != "cold"}
    cold = [r["bytes"] for key, r in results.items() if key[1] == "cold"]
    first = next(iter(outputs.values()))[0]
    same = all(b == first for rows in outputs.values() for b in rows) and all(
        b == first for b in cold
    )
    results["same_bytes"] = same
    print(
        "best.json: the same bytes in every run"
        + (" of both trees" if args.old else "")
        + ("" if same else " -- NO: they differ")
    )
    return results


if __name__ == "__main__":
    main()
