"""Faults a production run meets, provoked for real in subprocesses (no mocks of open):

- a full disk: a small tmpfs (ENOSPC; skipped where `mount -t tmpfs` is not allowed) or an RLIMIT_FSIZE limit
  with SIGXFSZ ignored (EFBIG): one line on stderr naming the file and the reason, exit 2, no traceback, no
  temporary file or staging folder left, previous complete outputs byte-identical;
- SIGTERM (os.kill on a running command): best so far written, checkpoint consistent, one line saying what
  was kept, exit 143; a second signal stops at once.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gaik_sim.model.robot import MODELS_DIR
from gaik_sim.model.robot_file import load_robot
from gaik_sim.solution import load_solution

pytestmark = pytest.mark.slow

SOLUTION = MODELS_DIR / "solutions" / "paper-energy.json"
ENV = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONDONTWRITEBYTECODE="1")


def _limit_file_size(max_bytes: int):
    def preexec():
        # a write beyond the limit then fails with EFBIG
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, max_bytes))

    return preexec


def gaik(
    command: str, *args, max_file_bytes: int | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    """`python -m gaik_sim.cli.<command> args`, optionally with every file it writes limited to max_file_bytes."""
    return subprocess.run(
        [sys.executable, "-m", f"gaik_sim.cli.{command}", *map(str, args)],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=timeout,
        check=False,
        preexec_fn=None if max_file_bytes is None else _limit_file_size(max_file_bytes),
    )


def one_line_error(proc, *needles: str) -> str:
    err = proc.stderr.strip()
    assert proc.returncode == 2, proc.stderr
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def leftovers(folder: Path) -> list[str]:
    """Temporary files, staging folders and locks under `folder`: a clean failure leaves none."""
    return sorted(
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.name.endswith((".tmp", ".probe", ".lock")) or ".partial-" in p.name
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture
def small_disk(tmp_path):
    """A mounting function: small_disk(kb) -> a fresh tmpfs of that size (skipped where mounting is not allowed)."""
    mounted = []

    def mount(kb: int) -> Path:
        where = tmp_path / f"disk{len(mounted)}"
        where.mkdir()
        if os.geteuid() != 0 or shutil.which("mount") is None:
            pytest.skip("mounting a tmpfs needs root")
        proc = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={kb}k", "tmpfs", str(where)],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A complete simulate-cycle run folder (cycle.mcap and summary.json) of the paper's energy cycle."""
    folder = tmp_path_factory.mktemp("sim") / "run"
    proc = gaik("simulate", "--solution", SOLUTION, "--out", folder)
    assert proc.returncode == 0, proc.stderr
    return folder


# -- a full disk -----------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_optimize_paper_on_a_full_disk_keeps_the_best_so_far(small_disk):
    """The issue's case: 300 KB hold the solution, not the 0.4 MB checkpoint of the paper's 240 x 60 population."""
    disk = small_disk(300)
    out = disk / "opt" / "best.json"
    proc = gaik("optimize", "--objective", "time", "--generations", "60", "--quiet", "--out", out)
    one_line_error(
        proc, "best.checkpoint.json: cannot write (No space left on device)", "best.json written"
    )
    opt = json.loads(out.read_text())["optimizer"]
    if opt["stop"] == "failed":
        # the periodic checkpoint (every 5 s) fell inside the run: a cold numba cache compiles the GA's
        # kernels in its first generation; the run stopped there with its best so far
        assert "best.checkpoint.json: cannot write" in opt["failure"] and opt["complete"] is False
        assert 1 <= opt["generations"] < 60
    else:  # the search ran to its end: a complete solution
        assert opt["stop"] == "generations" and opt["complete"] is True
        assert opt["generations"] == 60
    load_solution(out, load_robot())
    assert not out.with_name("best.checkpoint.json").exists() and leftovers(disk) == []


@pytest.mark.slow
def test_optimize_paper_file_too_large_keeps_the_previous_outputs(tmp_path):
    """EFBIG on a resumed run: neither the checkpoint nor best.json can be replaced; both keep their bytes."""
    out = tmp_path / "best.json"
    assert (
        gaik(
            "optimize", "--objective", "energy", "--generations", "20", "--quiet", "--out", out
        ).returncode
        == 0
    )
    before = snapshot(tmp_path)
    proc = gaik(
        "optimize",
        "--objective",
        "energy",
        "--generations",
        "40",
        "--resume",
        "--quiet",
        "--out",
        out,
        max_file_bytes=1000,
    )
    one_line_error(
        proc,
        "best.checkpoint.json: cannot write (File too large); its previous version is kept",
        "best.json not written (File too large; its previous version is kept)",
    )
    after = snapshot(tmp_path)
    for name in ("best.json", "best.checkpoint.json"):
        assert after[name] == before[name], name
    # the small run record could be written
    assert json.loads(after["best.run.json"])["written"] is False
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_optimize_exact_with_a_time_limit_file_too_large(tmp_path):
    out = tmp_path / "best.json"
    proc = gaik(
        "optimize",
        "--objective",
        "time",
        "--formulation",
        "exact",
        "--time-limit",
        "1",
        "--quiet",
        "--out",
        out,
        max_file_bytes=2000,
    )
    one_line_error(
        proc, "best.checkpoint.json: cannot write (File too large)", "best.json not written"
    )
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.slow
def test_optimize_exact_on_a_full_disk(small_disk):
    """A 16 KB disk holds the exact search's 5 KB checkpoint and solution once, not twice: the run ends
    with a full disk on a rewrite, the first complete versions are kept."""
    disk = small_disk(16)
    out = disk / "best.json"
    (disk / "filler").write_bytes(b"\0" * 4096)
    proc = gaik(
        "optimize",
        "--objective",
        "time",
        "--formulation",
        "exact",
        "--time-limit",
        "1",
        "--quiet",
        "--out",
        out,
    )
    # the first run fitted: fill the disk, then a resumed run cannot rewrite
    if proc.returncode == 0:
        before = snapshot(disk)
        (disk / "filler2").write_bytes(b"\0" * max(0, shutil.disk_usage(disk).free - 1024))
        proc = gaik(
            "optimize",
            "--objective",
            "time",
            "--formulation",
            "exact",
            "--time-limit",
            "2",
            "--resume",
            "--quiet",
            "--out",
            out,
        )
        one_line_error(proc, "No space left on device")
        after = snapshot(disk)
        assert after["best.json"] == before["best.json"]
        assert after["best.checkpoint.json"] == before["best.checkpoint.json"]
    else:
        one_line_error(proc, "No space left on device")
    assert leftovers(disk) == []


@pytest.mark.slow
def test_simulate_on_a_full_disk_writes_no_run_folder(small_disk):
    disk = small_disk(300)
    out = disk / "run"
    proc = gaik("simulate", "--solution", SOLUTION, "--out", out)
    one_line_error(
        proc, f"{out}/cycle.mcap: cannot write (No space left on device)", f"no {out} written"
    )
    assert os.listdir(disk) == []


@pytest.mark.slow
def test_simulate_refresh_file_too_large_keeps_the_run_folder(run_folder):
    before = snapshot(run_folder)
    proc = gaik("simulate", "--solution", SOLUTION, "--out", run_folder, max_file_bytes=64_000)
    one_line_error(
        proc,
        f"{run_folder}/cycle.mcap: cannot write (File too large)",
        f"{run_folder} keeps its previous files",
    )
    assert snapshot(run_folder) == before and leftovers(run_folder.parent) == []


@pytest.mark.slow
def test_energy_report_on_a_full_disk_keeps_the_run_folder(run_folder, small_disk, tmp_path):
    """The run folder (0.9 MB) fits on a 1,000 KB disk, its report (0.6 MB of pages and figures) does not."""
    disk = small_disk(1000)
    run = disk / "run"
    shutil.copytree(run_folder, run)
    before = snapshot(run)
    empty = tmp_path / "no-solutions"
    empty.mkdir()
    proc = gaik("report", "--run", run, "--candidates", "0", "--solutions-dir", empty)
    one_line_error(
        proc, "cannot write (No space left on device)", f"{run} keeps its previous files"
    )
    assert snapshot(run) == before and leftovers(disk) == []


# -- SIGTERM ---------------------------------------------------------------------------------------------------


def start(command: str, *args) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", f"gaik_sim.cli.{command}", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )


def wait_for(proc: subprocess.Popen, prefix: str) -> None:
    line = proc.stderr.readline()
    assert line.startswith(prefix), line + proc.stderr.read()


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["paper", "exact"])
def test_optimize_sigterm_saves_the_best_so_far(tmp_path, formulation):
    out = tmp_path / "best.json"
    proc = start(
        "optimize",
        "--objective",
        "time",
        "--formulation",
        formulation,
        "--time-limit",
        "60",
        "--out",
        out,
    )
    wait_for(proc, "gen")  # the loop runs
    sent = time.perf_counter()
    os.kill(proc.pid, signal.SIGTERM)
    err = proc.communicate(timeout=60)[1]
    took = time.perf_counter() - sent
    assert proc.returncode == 143, err
    last = err.strip().splitlines()[-1]
    assert (
        last.startswith("optimize-cycle: interrupted by SIGTERM: best ")
        and f"{out}: written" in last
    ), last
    assert "Traceback" not in err
    doc = json.loads(out.read_text())
    assert doc["optimizer"]["stop"] == "interrupted" and doc["optimizer"]["complete"] is False
    ckpt = json.loads(out.with_name("best.checkpoint.json").read_text())
    assert ckpt["state"]["generation"] == doc["optimizer"]["generations"] > 0
    assert json.loads(out.with_name("best.run.json").read_text())["stop"] == "interrupted"
    load_solution(out, load_robot())
    assert leftovers(tmp_path) == [] and took < 30
    # the checkpoint is consistent: the run resumes from it and completes
    if formulation == "paper":
        more = doc["optimizer"]["generations"] + 10
        proc = gaik(
            "optimize",
            "--objective",
            "time",
            "--generations",
            more,
            "--resume",
            "--quiet",
            "--out",
            out,
        )
        assert proc.returncode == 0, proc.stderr
        assert json.loads(out.read_text())["optimizer"]["generations"] == more


@pytest.mark.slow
def test_optimize_second_sigterm_stops_at_once(tmp_path):
    out = tmp_path / "best.json"
    proc = start("optimize", "--objective", "time", "--time-limit", "60", "--out", out)
    wait_for(proc, "gen")
    os.kill(proc.pid, signal.SIGTERM)
    os.kill(proc.pid, signal.SIGTERM)
    err = proc.communicate(timeout=30)[1]
    assert proc.returncode == 143 and "Traceback" not in err, err
    assert "SIGTERM" in err.strip().splitlines()[-1]
    if out.exists():  # whatever was written is complete
        load_solution(out, load_robot())
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_optimize_sigint_still_exits_130(tmp_path):
    out = tmp_path / "best.json"
    proc = start("optimize", "--objective", "time", "--time-limit", "60", "--out", out)
    wait_for(proc, "gen")
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("optimize-cycle: interrupted: best ")
    assert json.loads(out.read_text())["optimizer"]["stop"] == "interrupted"


@pytest.mark.slow
def test_bound_sigterm_says_what_it_kept(tmp_path):
    out = tmp_path / "bound.json"
    proc = start("bound", "--objective", "time", "--time-limit", "60", "--out", out)
    wait_for(proc, "bound-cycle: iteration 1:")
    os.kill(proc.pid, signal.SIGTERM)
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    doc = json.loads(out.read_text())
    assert doc["stop"] == "interrupted" and doc["iterations"] >= 1
    last = err.strip().splitlines()[-1]
    assert last.startswith(
        f"bound-cycle: interrupted by SIGTERM: {out} keeps iteration {doc['iterations']} "
        f"(bound {doc['bound']:.6g} s"
    ), last
    assert "continue with --resume" in last and "stop: interrupted" in stdout
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_sweep_sigterm_keeps_the_running_entry_and_starts_no_other(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'format = "gaik-sim/sweep@1"\nobjectives = ["time"]\nseeds = [0, 1]\ngenerations = 1000000\n'
    )
    out = tmp_path / "sweep"
    proc = start("optimize", "--sweep", sweep, "--out", out, "--executor", "serial")
    wait_for(proc, "sweep: 2 entries")
    time.sleep(2.0)  # the first entry runs
    os.kill(proc.pid, signal.SIGTERM)
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert (
        "sweep interrupted by SIGTERM: 0 entries finished, 1 interrupted" in err
        and "1 not started" in err
    ), err
    first = out / "time-paper-paper-seed0"
    doc = json.loads((first / "best.json").read_text())
    assert doc["optimizer"]["stop"] == "interrupted"
    assert (first / "best.checkpoint.json").exists() and not (first / "result.json").exists()
    assert not (out / "time-paper-paper-seed1").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert [e["status"] for e in summary["entries"]] == ["interrupted"]
    assert "| time-paper-paper-seed0 | interrupted |" in stdout


@pytest.mark.slow
def test_report_uncertainty_sigterm_keeps_the_previous_report(tmp_path):
    """SIGTERM while the uncertainty sets are simulated: exit 143, one line, and the report folder it
    was refreshing keeps its previous files, byte for byte."""
    out = tmp_path / "report"
    solution = SOLUTION
    first = gaik("report", "--solution", solution, "--out", out, "--candidates", "20", timeout=300)
    assert first.returncode == 0, first.stderr
    before = snapshot(out)
    proc = start(
        "report", "--solution", solution, "--out", out, "--candidates", "20", "--uncertainty", "64"
    )
    line = proc.stdout.readline()
    while line and not line.startswith("uncertainty:"):
        line = proc.stdout.readline()
    assert line.startswith("uncertainty:"), proc.stderr.read()
    os.kill(proc.pid, signal.SIGTERM)
    err = proc.communicate(timeout=120)[1].strip()
    assert proc.returncode == 143, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err and "SIGTERM" in err, err
    assert snapshot(out) == before and leftovers(tmp_path) == []
