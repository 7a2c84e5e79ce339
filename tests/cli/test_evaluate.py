"""`evaluate-cycle`: table and JSON output, and bad input as one line with exit code 2."""

import json
import subprocess
import sys

import pytest

from gaik_sim.cli.evaluate import main
from gaik_sim.model.robot import MODELS_DIR

ENERGY = str(MODELS_DIR / "solutions" / "paper-energy.json")


def test_json_matches_table11(capsys):
    assert main(["--solution", ENERGY, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert round(out["T_s"], 3) == 7.592
    assert round(out["A_rad"], 2) == 25.02
    assert out["E_Ws"] == pytest.approx(33143, abs=2)
    assert len(out["D_m"]) == len(out["T_seg_s"]) == 10
    assert set(out["FF"]) == {"time", "angle", "energy", "combined"}


def test_table_output(capsys):
    assert main(["--solution", ENERGY]) == 0
    out = capsys.readouterr().out
    assert "P10->P1" in out and "total" in out and "7.592" in out


def _exit_code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse exits from inside parse_args
        return exc.code


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--solution", "absent.json"], "absent.json: solution file not found"),
        (["--solution", ENERGY, "--bogus"], "unrecognized arguments: --bogus"),
        ([], "--solution"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, needle):
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_console_script_runs(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    proc = subprocess.run(
        [sys.executable, "-m", "gaik_sim.cli.evaluate", "--solution", str(bad)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert (
        proc.stderr.strip().startswith("evaluate-cycle: error:") and "Traceback" not in proc.stderr
    )
