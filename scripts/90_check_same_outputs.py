"""Check that two source trees of gaik-sim give the same outputs: no change of behaviour.

    python scripts/90_check_same_outputs.py OLD_TREE NEW_TREE [--work DIR]

Runs the same commands on OLD_TREE twice and on NEW_TREE once, each in a subprocess with cwd=TREE and
PYTHONPATH=TREE (checked: `import gaik_sim` must resolve into TREE, not to an installed copy), and compares:
  optimize-cycle --formulation paper --objective energy --seed 3 --generations 2000   best.json bytes
  optimize-cycle --formulation exact --objective time --seed 1 --generations 20       best.json bytes
  evaluate-cycle --solution models/solutions/paper-energy.json --json                 stdout bytes
  simulate-cycle --solution (same), and again with --motion topp                      summary.json values,
                                                                                      cycle.mcap bytes
  energy-report --solution (same)                                                     report.json values
JSON files are compared leaf by leaf after parsing: every number exactly (type and repr), every string, every
key. Budgets are counted in generations/iterations, never wall time. Whatever differs between the two runs of
OLD_TREE (JSON leaves, or byte offsets of an equally long file) is nondeterministic: it is printed and left
out of the comparison. Every run writes into the same folder (WORK/out, then moved aside), so paths given on
the command line are the same in every run; numba compiles into a fresh cache per run (WORK/numba-*), so no
stale cache of either tree takes part and nothing is written into the trees.
Prints one PASS/FAIL line per check; exit 0 if all pass, 1 if any fails, 2 if the check could not run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SOLUTION = "models/solutions/paper-energy.json"
LAUNCH = "import sys; from gaik_sim.cli.{} import main; sys.exit(main())"
# name, cli module, arguments ({out}: the run's output folder); the exact search and topp need an option
# the OLD tree's --help must offer (else that command is skipped with a note)
COMMANDS = [
    (
        "paper",
        "optimize",
        [
            "--formulation",
            "paper",
            "--objective",
            "energy",
            "--seed",
            "3",
            "--generations",
            "2000",
            "--quiet",
            "--out",
            "{out}/paper/best.json",
        ],
    ),
    (
        "exact",
        "optimize",
        [
            "--formulation",
            "exact",
            "--objective",
            "time",
            "--seed",
            "1",
            "--generations",
            "20",
            "--quiet",
            "--out",
            "{out}/exact/best.json",
        ],
    ),
    ("evaluate", "evaluate", ["--solution", SOLUTION, "--json"]),
    ("sim", "simulate", ["--solution", SOLUTION, "--out", "{out}/sim"]),
    ("topp", "simulate", ["--solution", SOLUTION, "--motion", "topp", "--out", "{out}/topp"]),
    ("report", "report", ["--solution", SOLUTION, "--out", "{out}/report"]),
]
NEEDS = {"exact": ("optimize", "--generations"), "topp": ("simulate", "topp")}
# command, artefact (relative to the run folder), how it is compared
CHECKS = [
    ("paper", "paper/best.json", "bytes"),
    ("exact", "exact/best.json", "bytes"),
    ("evaluate", "evaluate.stdout", "bytes"),
    ("sim", "sim/summary.json", "json"),
    ("sim", "sim/cycle.mcap", "bytes"),
    ("topp", "topp/summary.json", "json"),
    ("topp", "topp/cycle.mcap", "bytes"),
    ("report", "report/report.json", "json"),
]


class Abort(Exception):
    """The check itself cannot run (exit 2)."""


def python(tree: Path, env: dict, code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=tree, env=env, capture_output=True, check=False
    )


def last_line(stderr: bytes) -> str:
    lines = stderr.decode(errors="replace").strip().splitlines()
    return lines[-1] if lines else "(no message)"


def tree_env(tree: Path, cache: Path) -> dict:
    return {
        **os.environ,
        "PYTHONPATH": str(tree),
        "PYTHONDONTWRITEBYTECODE": "1",
        "NUMBA_CACHE_DIR": str(cache),
    }


def check_import(tree: Path, env: dict) -> None:
    """gaik_sim and the cli modules used must come from `tree`; gaik_sim.__file__ is printed."""
    modules = ["gaik_sim"] + sorted({f"gaik_sim.cli.{m}" for _, m, _ in COMMANDS})
    code = (
        "import importlib, sys; [print(importlib.import_module(m).__file__) for m in sys.argv[1:]]"
    )
    proc = python(tree, env, code, *modules)
    files = proc.stdout.decode().split()
    print(f"{tree}: gaik_sim.__file__ = {files[0] if files else '?'}")
    for module, file in zip(modules, files, strict=False):
        if not Path(file).resolve().is_relative_to(tree / "gaik_sim"):
            raise Abort(f"{tree}: {module} resolves to {file}, not into the tree")
    if proc.returncode or len(files) != len(modules):
        raise Abort(f"{tree}: import failed: {last_line(proc.stderr)}")


def run_tree(tree: Path, label: str, work: Path, commands: list) -> tuple[Path, dict[str, str]]:
    """Run `commands` on `tree` into WORK/out, then move that to WORK/label; (folder, {command: error})."""
    out, env = work / "out", tree_env(tree, work / f"numba-{label}")
    out.mkdir()
    errors, started = {}, time.perf_counter()
    for name, module, args in commands:
        proc = python(tree, env, LAUNCH.format(module), *(a.format(out=out) for a in args))
        if proc.returncode:
            errors[name] = f"exit {proc.returncode}: {last_line(proc.stderr)}"
        elif name == "evaluate":
            (out / "evaluate.stdout").write_bytes(proc.stdout)
    print(f"{label}: {len(commands)} commands in {time.perf_counter() - started:.0f} s")
    return out.rename(work / label), errors


def leaves(doc, path: str = "") -> dict[str, str]:
    """{key path: 'type repr'} of every leaf (empty containers included) of a parsed JSON document."""
    if isinstance(doc, dict | list) and doc:
        items = doc.items() if isinstance(doc, dict) else enumerate(doc)
        out = {}
        for k, v in items:
            out.update(leaves(v, f"{path}.{k}" if isinstance(doc, dict) else f"{path}[{k}]"))
        return out
    return {path.lstrip(".") or "<root>": f"{type(doc).__name__} {doc!r}"}


def compare_json(old: bytes, again: bytes, new: bytes) -> tuple[str | None, str, list[str]]:
    """(first difference or None, what was compared, excluded key paths)."""
    a, b, c = (leaves(json.loads(x)) for x in (old, again, new))
    noisy = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    keys = [k for k in [*a, *(k for k in c if k not in a)] if k not in noisy]
    what = f"parsed JSON, {len(keys)} leaves"
    for k in keys:
        if a.get(k) != c.get(k):
            return (
                f"first difference at {k}: old {a.get(k, '<missing>')}, new {c.get(k, '<missing>')}",
                what,
                noisy,
            )
    return None, what, noisy


def ranges(offsets: list[int]) -> list[str]:
    """[3, 4, 5, 9] -> ['3-5', '9']."""
    out, start = [], None
    for i, x in enumerate(offsets):
        start = x if start is None else start
        if i + 1 == len(offsets) or offsets[i + 1] != x + 1:
            out.append(f"{start}-{x}" if x > start else str(x))
            start = None
    return out


def compare_bytes(old: bytes, again: bytes, new: bytes) -> tuple[str | None, str, list[str]]:
    """As compare_json, byte by byte; offsets differing between the two old runs are masked."""
    noisy: list[int] = []
    if old != again:
        if len(old) != len(again):
            return (
                f"OLD tree itself is nondeterministic: {len(old)} then {len(again)} bytes",
                "bytes",
                [],
            )
        noisy = [i for i, (x, y) in enumerate(zip(old, again, strict=True)) if x != y]
    what = f"bytes, {len(old):,}" + (f" ({len(noisy)} masked)" if noisy else "")
    masked = set(noisy)
    first = next(
        (i for i, (x, y) in enumerate(zip(old, new, strict=False)) if x != y and i not in masked),
        None,
    )
    if first is None and len(old) != len(new):
        first = min(len(old), len(new))
    if first is None:
        return None, what, [f"byte offsets {', '.join(ranges(noisy))}"] if noisy else []
    why = f"first differing byte at offset {first} (old {len(old):,} bytes, new {len(new):,})"
    try:
        as_json, _, _ = compare_json(old, old, new)
        why += f"; as JSON: {as_json}" if as_json else ""
    except ValueError:  # not JSON (an MCAP recording)
        pass
    return why, what, [f"byte offsets {', '.join(ranges(noisy))}"] if noisy else []


def help_text(tree: Path, env: dict, module: str) -> str:
    return python(tree, env, LAUNCH.format(module), "--help").stdout.decode()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old", type=Path, help="reference source tree")
    p.add_argument("new", type=Path, help="source tree to check against it")
    p.add_argument(
        "--work",
        type=Path,
        default=None,
        help="empty or new output folder (default: a temporary one, removed if every check passes)",
    )
    args = p.parse_args()
    old, new = args.old.resolve(), args.new.resolve()
    work = args.work.resolve() if args.work else Path(tempfile.mkdtemp(prefix="gaik-same-outputs-"))
    if work.exists() and any(work.iterdir()):
        raise Abort(f"{work}: not empty")
    work.mkdir(parents=True, exist_ok=True)
    print(f"outputs in {work}")
    for tree in (old, new):
        if not (tree / "gaik_sim").is_dir():
            raise Abort(f"{tree}: no gaik_sim package in it")
        check_import(tree, tree_env(tree, work / "numba-import"))
    started = time.perf_counter()
    commands = []
    for name, module, argv in COMMANDS:
        module_needed, option = NEEDS.get(name, (module, ""))
        if option in help_text(old, tree_env(old, work / "numba-help"), module_needed):
            commands.append((name, module, argv))
        else:
            print(f"SKIP  {name}: {module_needed} of the OLD tree has no {option} option")
    runs, errors = {}, {}
    for label, tree in (("old-1", old), ("old-2", old), ("new", new)):
        runs[label], errors[label] = run_tree(tree, label, work, commands)
        if label.startswith("old") and errors[label]:
            raise Abort(f"OLD tree failed: {errors[label]}")
    exact = work / "old-1" / "exact" / "best.run.json"
    if exact.exists() and json.loads(exact.read_text()).get("stop") != "generations":
        print(
            "NOTE  exact: the OLD run did not stop on its iteration budget; its output may depend on wall time"
        )
    failed = 0
    for name, artefact, how in CHECKS:
        if name not in {c[0] for c in commands}:
            continue
        if name in errors["new"]:
            why, what, noisy = f"command failed in NEW tree, {errors['new'][name]}", how, []
        elif not (runs["new"] / artefact).exists():
            why, what, noisy = "missing in NEW tree", how, []
        else:
            old_1, old_2, got = (
                (runs[k] / artefact).read_bytes() for k in ("old-1", "old-2", "new")
            )
            why, what, noisy = (compare_json if how == "json" else compare_bytes)(old_1, old_2, got)
        failed += why is not None
        print(f"{'FAIL' if why else 'PASS'}  {artefact}: {what}" + (f"; {why}" if why else ""))
        print(
            f"      nondeterministic in OLD tree, excluded: {', '.join(noisy) if noisy else 'nothing'}"
        )
    print(
        f"{'all checks passed' if not failed else f'{failed} check(s) failed'} "
        f"in {time.perf_counter() - started:.0f} s"
    )
    if not failed and args.work is None:
        shutil.rmtree(work)
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Abort as exc:
        print(f"ERROR {exc}", file=sys.stderr)
        sys.exit(2)
