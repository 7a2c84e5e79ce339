"""scripts/23_bench_report.py: the report benchmark runs, prints its figures, and two runs write the same files."""

from __future__ import annotations

import pytest
from conftest import load_script


@pytest.mark.slow
def test_bench_report_tiny(capsys):
    bench = load_script("23_bench_report.py")
    assert bench.main(["--candidates", "4", "--uncertainty", "2", "--repeats", "2"]) == 0
    out = capsys.readouterr().out
    assert "s wall" in out and "s CPU" in out and "load" in out
    assert "per parameter set" in out
    assert "the same report.json, report.md, report.html and figures in all 2 runs" in out
