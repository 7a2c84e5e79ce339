"""Benchmark `energy-report`: the nominal report and the report with `--uncertainty N`, each in a fresh process.

    python scripts/23_bench_report.py [--solution models/solutions/paper-energy.json] [--candidates 300]
        [--uncertainty 64] [--repeats 1] [--old PATH ...]
    python scripts/23_bench_report.py --figures REPORT_DIR [--repeats 3]
    python scripts/23_bench_report.py --profile [--old PATH ...]

Runs `energy-report --solution S --out TMP` and the same with `--uncertainty N`, `--repeats` times each, in
subprocesses of this tree (PYTHONPATH set to it), and, with `--old PATH`, of another checkout side by side
(e.g. a `git worktree` of the commit before a change): the runs alternate between the trees so that both see
the same load. Prints per run the wall time, the CPU time of the command and its worker processes
(resource.getrusage of the children) and the 1-minute load average before it; then per tree the best wall
and CPU figures, the wall and CPU time of each figure (every `plot_*` call of `report.document` timed in the
run), the cost of a parameter set (the uncertainty run less the nominal run, over N), whether each tree wrote
the same files in all its runs and whether the trees wrote the same report.json, report.md and report.html
(byte for byte; figures that a change draws differently are named, not counted as a failure). Other jobs on the machine
slow every wall figure down: the load average says how much, the CPU figures what the report itself costs.

With `--figures REPORT_DIR` (a folder the report was written into, with its run) it only redraws that
report's figures with this tree's `document.write_figures`, `--repeats` times in this process, into a
temporary folder, and prints the ms per figure (the first round pays for importing matplotlib).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCRIPT = Path(__file__).resolve()
HERE = SCRIPT.parents[1]
TIMED_RUN = "--timed-run"  # the subprocess's first argument: run timed_report


def timed_plots(module, times: dict) -> None:
    """Wrap every plot_* of `module` so that each call adds its wall and CPU time [s] to times[file name]."""

    def timed(plot):
        def call(path, *args, **kwargs):
            t, c = time.perf_counter(), time.process_time()
            plot(path, *args, **kwargs)
            w, u = times.get(Path(path).name, (0.0, 0.0))
            times[Path(path).name] = (w + time.perf_counter() - t, u + time.process_time() - c)

        return call

    for name in [n for n in vars(module) if n.startswith("plot_")]:
        setattr(module, name, timed(getattr(module, name)))


def figure_rounds(folder: Path, repeats: int) -> list[dict]:
    """Redraw the figures of the report in `folder` `repeats` times: per round {file: (wall, CPU) [s]}."""
    import gaik_sim.report.document as document
    from gaik_sim.report.inputs import load_run, run_robot

    doc = json.loads((folder / "report.json").read_text())
    trace = load_run(folder, run_robot(folder)).trace
    rounds = []
    with tempfile.TemporaryDirectory(prefix="bench-figures-") as tmp:
        for _ in range(repeats):
            times: dict = {}
            plots = {n: getattr(document, n) for n in vars(document) if n.startswith("plot_")}
            timed_plots(document, times)
            try:
                document.write_figures(Path(tmp), doc, trace)
            finally:
                for n, f in plots.items():
                    setattr(document, n, f)
            rounds.append(times)
    return rounds


def print_figures(folder: Path, repeats: int) -> None:
    """--figures: ms per figure, wall / CPU, in each round and the best of the rounds after the first (which
    pays for the imports), with the load."""
    load = os.getloadavg()[0]
    rounds = figure_rounds(folder, repeats)
    print(f"figures of {folder}, {repeats} rounds in one process (load {load:.2f}), ms wall / CPU")
    rows = {name: [r[name] for r in rounds] for name in rounds[0]}
    rows["total"] = [tuple(sum(v[i] for v in r.values()) for i in (0, 1)) for r in rounds]
    for name, cells in rows.items():
        rest = cells[1:] or cells
        best = (min(w for w, _ in rest), min(c for _, c in rest))
        text = "  ".join(f"{1e3 * w:5.0f} / {1e3 * c:5.0f}" for w, c in cells)
        print(f"  {name:20s} {text}   best {1e3 * best[0]:5.0f} / {1e3 * best[1]:5.0f}")


def timed_report(times_file: str, argv: list[str]) -> int:
    """energy-report `argv` in this process with its figures timed, the times written to `times_file`."""
    import gaik_sim.report.document as document
    from gaik_sim.cli.report import main as report_main

    times: dict = {}
    timed_plots(document, times)
    rc = report_main(argv)
    Path(times_file).write_text(json.dumps(times))
    return rc


def run_report(tree: Path, solution: str, out: Path, extra: list[str]) -> dict:
    """One `energy-report` in a fresh process of `tree`: wall [s], CPU [s] (process and workers), load,
    and per figure {file: [wall, CPU] [s]}."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    times_file = out.parent / f"{out.name}-figures.json"
    cmd = [sys.executable, str(SCRIPT), TIMED_RUN, str(times_file), "--solution", solution]
    cmd += ["--out", str(out)]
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
    figures = json.loads(times_file.read_text())
    return {"wall_s": wall, "cpu_s": cpu, "load": load, "out": out, "figures": figures}


def outputs(folder: Path) -> dict[str, bytes]:
    """The report's files (not the MCAP and summary, which simulate-cycle writes)."""
    return {
        p.name: p.read_bytes()
        for p in sorted(folder.iterdir())
        if p.suffix == ".png" or p.name in ("report.json", "report.md", "report.html")
    }


def _differing(a: dict, b: dict) -> list[str]:
    return sorted(n for n in a.keys() | b.keys() if a.get(n) != b.get(n))


def compare(kind: str, trees: list[Path], results: dict) -> bool:
    """Print whether each tree wrote the same files in all its runs and whether the trees wrote the same
    pages (report.json, report.md, report.html; figures drawn differently are named, not a failure).
    False where a tree's runs or the trees' pages differ."""
    ok = True
    firsts = []
    for tree in trees:
        runs = results[(kind, str(tree))]
        first = outputs(runs[0]["out"])
        firsts.append(first)
        for res in runs[1:]:
            diff = _differing(first, outputs(res["out"]))
            if diff:
                ok = False
                print(
                    f"  {kind}: {res['out'].name} differs from {tree}'s first run in {', '.join(diff)}"
                )
    n = len(results[(kind, str(trees[0]))])
    if ok and n > 1:
        each = " of each tree" if len(trees) > 1 else ""
        print(
            f"  {kind}: the same report.json, report.md, report.html and figures in all {n} runs{each}"
        )
    for tree, other in zip(trees[1:], firsts[1:], strict=True):
        diff = _differing(firsts[0], other)
        pages = [d for d in diff if not d.endswith(".png")]
        if pages:
            ok = False
            print(f"  {kind}: {tree} wrote other {', '.join(pages)}")
        else:
            print(f"  {kind}: {tree} wrote the same report.json, report.md and report.html")
        if len(diff) > len(pages):
            print(
                f"  {kind}: figures drawn differently by {tree}: {', '.join(d for d in diff if d.endswith('.png'))}"
            )
    return ok


# The nominal report's parts, by cProfile's cumulative time in one process of a tree (module, function).
PROFILED_PARTS = {
    "the figures, drawn and written": None,  # every plot_* function of report/render
    "the time study": ("report/studies/timing.py", "time_study"),
    "the solutions and the run simulated (simulate_cycle)": ("sim/cycle.py", "simulate_cycle"),
    "the run simulated with its MCAP (--solution)": ("cli/report.py", "_simulated"),
    "the run read back from its MCAP": ("report/inputs.py", "load_run"),
    "the ranking candidates drawn": ("report/studies/ranking.py", "candidate_groups"),
    "the ranking study": ("report/studies/ranking.py", "candidate_study"),
    "importing the CLI": ("cli/report.py", "<module>"),
}
_PROFILE = """
import cProfile, pstats, sys, json
pr = cProfile.Profile(); pr.enable()
from gaik_sim.cli.report import main
main(sys.argv[1:])
pr.disable()
st = pstats.Stats(pr).stats
print(json.dumps([[f, fn, v[3]] for (f, _, fn), v in st.items()]))
"""


def profile_parts(tree: Path, solution: str, out: Path) -> dict[str, float]:
    """PROFILED_PARTS of one nominal report in a fresh process of `tree` [s under cProfile], and "all"."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, "-c", _PROFILE, "--solution", solution, "--out", str(out)]
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    parts = {}
    for name, key in PROFILED_PARTS.items():
        if key is None:
            parts[name] = sum(
                c for f, fn, c in rows if "report/render" in f and fn.startswith("plot_")
            )
        else:
            parts[name] = max(
                (c for f, fn, c in rows if f.endswith(key[0]) and fn == key[1]), default=0.0
            )
    parts["all"] = max(c for f, fn, c in rows if f.endswith("cli/report.py") and fn == "main")
    return parts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--solution", default="models/solutions/paper-energy.json")
    p.add_argument("--candidates", type=int, default=300)
    p.add_argument("--uncertainty", type=int, default=64, help="parameter sets (0: nominal only)")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument(
        "--old", action="append", default=[], help="another checkout to time side by side"
    )
    p.add_argument(
        "--figures", metavar="REPORT_DIR", help="only redraw this report's figures, timed"
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="only profile one nominal report per tree: seconds per part under cProfile",
    )
    args = p.parse_args(argv)
    if args.profile:
        trees = [HERE] + [Path(t).resolve() for t in args.old]
        solution = str((HERE / args.solution).resolve())
        with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
            found = [profile_parts(t, solution, Path(tmp) / f"r{k}") for k, t in enumerate(trees)]
        print(f"the nominal report under cProfile [s], load average {os.getloadavg()[0]:.2f}")
        print(f"  {'part':55s}" + "".join(f" {str(t)[-14:]:>14s}" for t in trees))
        for name in [*PROFILED_PARTS, "all"]:
            print(f"  {name:55s}" + "".join(f" {f[name]:14.2f}" for f in found))
        return 0
    if args.figures:
        print_figures(Path(args.figures), args.repeats)
        return 0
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
                    fig_wall, fig_cpu = (sum(v[i] for v in res["figures"].values()) for i in (0, 1))
                    print(
                        f"  {kind:16s} {tree}: {res['wall_s']:6.2f} s wall, {res['cpu_s']:6.2f} s CPU "
                        f"(load {res['load']:.2f}); figures {fig_wall:5.2f} s wall, {fig_cpu:5.2f} s CPU",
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
            for kind in kinds:
                runs = results[(kind, str(tree))]
                per = ", ".join(
                    f"{Path(name).stem} {1e3 * min(r['figures'][name][0] for r in runs):.0f}/"
                    f"{1e3 * min(r['figures'][name][1] for r in runs):.0f}"
                    for name in runs[0]["figures"]
                )
                print(f"  {tree}: {kind:16s} figures, best ms wall/CPU: {per}")
            if args.uncertainty > 0:
                (w0, c0), (w1, c1) = best["nominal"], best[f"uncertainty {args.uncertainty}"]
                print(
                    f"  {tree}: per parameter set {1e3 * (w1 - w0) / args.uncertainty:.0f} ms wall, "
                    f"{1e3 * (c1 - c0) / args.uncertainty:.0f} ms CPU (uncertainty run less nominal, "
                    f"over {args.uncertainty})"
                )
        same = True
        for kind in kinds:
            same &= compare(kind, trees, results)
    return 0 if same else 1


if __name__ == "__main__":
    if sys.argv[1:2] == [TIMED_RUN]:
        sys.exit(timed_report(sys.argv[2], sys.argv[3:]))
    sys.exit(main())
