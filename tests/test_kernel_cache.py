"""gaik_sim.kernel_cache: a cached kernel follows a change to the file of a kernel it calls."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from gaik_sim.kernel_cache import source_stamp

CALLER = """
import numba
from a import f

@numba.njit(cache=True)
def g():
    return f()
"""
CALLEE = """
import numba

@numba.njit(cache=True)
def f():
    return {value}
"""
RUN = """
import sys
from pathlib import Path
sys.path.insert(0, {root!r})
if {stamped}:
    from gaik_sim.kernel_cache import stamp_kernels
    stamp_kernels(Path({root!r}))
import b
print(b.g(), sum(b.g.stats.cache_hits.values()))
"""


def _run(root, stamped: bool) -> tuple[int, int]:
    """(g(), cache hits of g) in a fresh process."""
    code = textwrap.dedent(RUN.format(root=str(root), stamped=stamped))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    value, hits = out.stdout.split()
    return int(value), int(hits)


@pytest.mark.slow
@pytest.mark.parametrize("stamped", [False, True])
def test_a_callers_cache_follows_its_callees_file_only_when_stamped(tmp_path, stamped):
    (tmp_path / "b.py").write_text(CALLER)
    (tmp_path / "a.py").write_text(CALLEE.format(value=1))
    assert _run(tmp_path, stamped) == (1, 0)  # compiled and cached
    assert _run(tmp_path, stamped) == (1, 1)  # loaded from the cache
    (tmp_path / "a.py").write_text(CALLEE.format(value=2))  # the caller's file untouched
    # numba alone keeps the caller's stale machine code; stamped, it recompiles
    assert _run(tmp_path, stamped) == ((2, 0) if stamped else (1, 1))


def test_the_stamp_covers_every_source_file_and_only_those(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    first = source_stamp(tmp_path)
    (tmp_path / "notes.txt").write_text("not a source")
    assert source_stamp(tmp_path) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert source_stamp(tmp_path) != first
