"""scripts/01_reproduce_paper.py: the reproduction page shows every table and what matches."""

import pytest
from conftest import ROOT, load_script


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    mod = load_script("01_reproduce_paper.py")
    out = tmp_path_factory.mktemp("paper") / "reproduction.md"
    mod.main(["--out", str(out)])
    return mod, out.read_text()


def test_page_has_every_table(reproduction):
    _, text = reproduction
    for a, b in ((3, 4), (5, 6), (7, 8), (9, 10)):
        assert f"Tables {a} and {b}" in text
    # every printed segment table
    assert sum(line.startswith("| P10->P1 |") for line in text.splitlines()) == 4
    assert "The smallest positioning error any cycle can have is D_tr = 0.051" in text


def test_energy_and_combined_match_after_the_shift(reproduction, robot, paper):
    mod, _ = reproduction
    result = mod.reproduce(paper, robot)
    for name in ("energy", "combined"):
        s = result["solutions"][name]
        assert s["shift"] == 1
        assert all(r["T_match"] and r["A_match"] for r in s["rows"])
        assert s["totals"]["T_match"] and s["totals"]["A_match"]
    for name in ("time", "angle"):
        s = result["solutions"][name]
        assert not (s["totals"]["T_match"] and s["totals"]["A_match"])
        assert sum(r["T_match"] and r["A_match"] for r in s["rows"]) <= 2


def test_only_p9_is_out_of_reach(reproduction, robot, paper):
    mod, _ = reproduction
    reach = mod.reproduce(paper, robot)["reach"]
    distances = [r["distance_m"] for r in reach]
    assert distances[8] == pytest.approx(0.0513, abs=0.0005)
    assert reach[8]["at_limit"] == ["psi"]
    assert max(distances[:8] + distances[9:]) < 1e-6


def test_the_paper_solution_files_are_what_the_import_script_writes(tmp_path):
    """models/solutions/paper-*.json are the paper's printed tables (models/paper) through scripts/00."""
    load_script("00_import_paper_solutions.py").main(["--out", str(tmp_path)])
    for objective in ("time", "angle", "energy", "combined"):
        name = f"paper-{objective}.json"
        assert (tmp_path / name).read_bytes() == (
            ROOT / "models" / "solutions" / name
        ).read_bytes(), name
