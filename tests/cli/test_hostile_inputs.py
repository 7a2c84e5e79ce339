"""Every command refuses hostile files the way the README promises: exit 2, one stderr line, no traceback,
nothing new on disk.

A property-based battery feeds each command's file arguments (solution, robot, points, sweep, run folder,
checkpoint) truncated, retyped, huge, non-finite, duplicated and binary variants of real files; special
files (devices, FIFOs, symlinks to them, folders) and the issue's cases are regression tests. Commands run
in-process (`main(argv)`), with the working folder inside tmp_path so that anything written shows.
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaik_sim.cli import bound, evaluate, generate_model, optimize, report, simulate
from gaik_sim.cli.common import run
from gaik_sim.errors import InputError
from gaik_sim.fileio import MAX_INPUT_BYTES, read_input_bytes, read_json, staged_folder
from gaik_sim.jobs.output import CHECKPOINT_FORMAT
from gaik_sim.model.points import DEFAULT_POINTS_PATH
from gaik_sim.model.robot import DEFAULT_ROBOT_PATH, MODELS_DIR

SOLUTION = MODELS_DIR / "solutions" / "paper-energy.json"
BATTERY = settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


class Huge(int):
    """An integer written with `digits` digits (Python itself refuses to print one past 4,300)."""

    def __new__(cls, digits: int):
        obj = super().__new__(cls, 7)
        obj.digits = digits
        return obj

    def text(self) -> str:
        return "9" * self.digits


class Deep(list):
    """A list nested 5,000 deep (beyond the parsers' recursion limits)."""

    def text(self) -> str:
        return "[" * 5000 + "]" * 5000


HOSTILE = (
    '<a&"b>',
    [1, 2],
    {"a": 1},
    True,
    None,
    math.nan,
    math.inf,
    -math.inf,
    1e300,
    -1e308,
    10**39,
    Huge(401),
    Huge(5000),
    Deep(),
)


# -- writers that can say anything: JSON and TOML with duplicate keys, huge integers, NaN ------------------


class Dup(dict):
    """A table written with its first key twice (the second time with `value`)."""

    value = "duplicate"


def to_json(obj) -> str:
    if isinstance(obj, (Huge, Deep)):
        return obj.text()
    if isinstance(obj, dict):
        items = [f"{json.dumps(k)}: {to_json(v)}" for k, v in obj.items()]
        if isinstance(obj, Dup) and obj:
            items.append(f"{json.dumps(next(iter(obj)))}: {to_json(obj.value)}")
        return "{" + ", ".join(items) + "}"
    if isinstance(obj, list):
        return "[" + ", ".join(to_json(v) for v in obj) + "]"
    return json.dumps(obj)  # NaN / Infinity as JavaScript writes them


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_value(v) -> str:
    if isinstance(v, (Huge, Deep)):
        return v.text()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, (int, str)):
        return str(v) if isinstance(v, int) else json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return '"null"'  # TOML has no null: a string where a number or table belongs


def _is_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def to_toml(doc: dict, prefix: str = "") -> str:
    lines = [
        f"{_toml_key(k)} = {_toml_value(v)}"
        for k, v in doc.items()
        if not isinstance(v, dict) and not _is_tables(v)
    ]
    if isinstance(doc, Dup) and doc:
        lines.append(f"{_toml_key(next(iter(doc)))} = {_toml_value(doc.value)}")
    for k, v in doc.items():
        name = f"{prefix}{_toml_key(k)}"
        if isinstance(v, dict):
            lines += [f"[{name}]", to_toml(v, name + ".")]
        elif _is_tables(v):
            for table in v:
                lines += [f"[[{name}]]", to_toml(table, name + ".")]
    return "\n".join(lines) + "\n"


# -- the files, and where in them a change must be refused ---------------------------------------------


def _paths(obj, prefix=()):
    """Every position in a document (containers too), as key tuples."""
    items = (
        obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    )
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


def _replace(doc, path, value):
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(doc, dict):
        return type(doc)(
            {k: (_replace(v, rest, value) if k == head else v) for k, v in doc.items()}
        )
    return [(_replace(v, rest, value) if i == head else v) for i, v in enumerate(doc)]


def _get(doc, path):
    for key in path:
        doc = doc[key]
    return doc


SWEEP = {
    "format": "gaik-sim/sweep@1",
    "objectives": ["time"],
    "formulations": ["paper"],
    "seeds": [0],
    "generations": 1,
    "time_limit_s": 5.0,
    "energy_model": "analytic",
    "ga": {
        "population_size": 8,
        "mutation_rate": 0.1,
        "crossover": "line",
        "crossover_extension": 0.25,
    },
    "weights": {"w": {"beta": 20.0, "D_unit": "mm"}},
}


def _checkpoint() -> dict:
    joints = json.loads(SOLUTION.read_text())["joints_rad"]
    flat = [x for row in joints for x in row]
    return {
        "format": CHECKPOINT_FORMAT,
        "state": {"population": [flat, flat], "fitness": [1.0, 2.0]},
    }


# file kind: (the real document, its format, positions whose change must be refused, values to refuse there)
def _kinds() -> dict:
    solution = json.loads(SOLUTION.read_text())
    robot = tomllib.loads(DEFAULT_ROBOT_PATH.read_text())
    points = tomllib.loads(DEFAULT_POINTS_PATH.read_text())
    not_null = tuple(v for v in HOSTILE if v is not None)
    checked = (
        "format",
        "robot",
        "points_m",
        "joints_rad",
        "joint_range_tolerance_rad",
        "objective",
        "formulation",
        "optimizer",
    )
    return {
        "solution": (
            solution,
            "json",
            [
                p
                for p in _paths(solution)
                if p[0] in checked and (p[0] != "optimizer" or p == ("optimizer",))
            ],
            HOSTILE,
        ),
        "robot": (robot, "toml", [p for p in _paths(robot) if p[0] != "description"], not_null),
        "points": (points, "toml", [p for p in _paths(points) if p[0] != "name"], not_null),
        "sweep": (SWEEP, "toml", list(_paths(SWEEP)), not_null),
        "checkpoint": (
            _checkpoint(),
            "json",
            [("format",), ("state",), ("state", "population")]
            + [p for p in _paths(_checkpoint()) if p[:2] == ("state", "population")],
            tuple(v for v in HOSTILE if v is not True),
        ),
    }


KINDS = _kinds()


def _valid(kind: str, path: tuple, value) -> bool:
    """The few changes a file may legitimately carry: no objective or formulation stated, any optimizer
    record, other seeds."""
    if kind == "sweep" and path == ("seeds",):
        return value == [1, 2]
    if kind == "solution" and path in (("objective",), ("formulation",)):
        return value is None
    return kind == "solution" and path == ("optimizer",) and isinstance(value, dict)


@st.composite
def hostile_text(draw, kind: str) -> bytes:
    """A file of `kind` that must be refused: retyped / huge / non-finite at a checked position,
    a duplicated key, truncated, or binary noise."""
    doc, fmt, paths, values = KINDS[kind]
    dump = to_json if fmt == "json" else to_toml
    how = draw(st.sampled_from(["value", "value", "value", "duplicate", "truncate", "binary"]))
    if how == "value":
        path = draw(st.sampled_from(paths))
        value = draw(
            st.sampled_from(
                [v for v in values if v != _get(doc, path) and not _valid(kind, path, v)]
            )
        )
        return dump(_replace(doc, path, value)).encode()
    if how == "duplicate":
        tables = [()] + [p for p in _paths(doc) if isinstance(_get(doc, p), dict) and _get(doc, p)]
        path = draw(st.sampled_from(tables))
        return dump(_replace(doc, path, Dup(_get(doc, path)) if path else Dup(doc))).encode()
    text = dump(doc)
    # cut before a required value closes: a key or table is always lost or broken
    if how == "truncate":
        end = {
            "points": text.rstrip().rfind("]"),
            "sweep": text.find('objectives = ["time"]') + 20,
            "robot": text.rfind("\n["),
        }.get(kind, text.rstrip().rfind("}"))
        return text[: draw(st.integers(0, max(end, 0)))].encode()
    return draw(st.binary(max_size=300))


# -- the commands ---------------------------------------------------------------------------------------


def _snapshot(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def call(main, argv, capfd) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors exit directly
        code = exc.code
    out, err = capfd.readouterr()
    return code, out, err


def assert_refused(main, argv, capfd, root: Path, before: set) -> str:
    code, out, err = call(main, argv, capfd)
    assert code == 2, (argv, code, out[-500:], err[-2000:])
    assert err.endswith("\n") and err.count("\n") == 1, err[-2000:]
    assert "Traceback" not in err and "Traceback" not in out
    assert _snapshot(root) == before, sorted(_snapshot(root) ^ before)
    return err


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """A real simulate-cycle run folder (summary.json + cycle.mcap) for energy-report --run."""
    out = tmp_path_factory.mktemp("run") / "run"
    assert simulate.main(["--solution", str(SOLUTION), "--out", str(out)]) == 0
    return out


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """tmp_path with the working folder inside it (default outputs such as runs/ land there)."""
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    return tmp_path


# command, file kind, argv with {} for the hostile file; out arguments point into the sandbox.
COMMANDS = [
    (evaluate.main, "solution", ["--solution", "{}"]),
    (evaluate.main, "robot", ["--solution", SOLUTION, "--robot", "{}"]),
    (simulate.main, "solution", ["--solution", "{}", "--out", "{out}"]),
    (simulate.main, "robot", ["--solution", SOLUTION, "--robot", "{}", "--out", "{out}"]),
    (generate_model.main, "robot", ["--robot", "{}", "--out", "{out}"]),
    (generate_model.main, "points", ["--points", "{}", "--out", "{out}"]),
    (
        optimize.main,
        "points",
        ["--objective", "time", "--generations", "1", "--points", "{}", "--out", "{out}/b.json"],
    ),
    (
        optimize.main,
        "robot",
        ["--objective", "time", "--generations", "1", "--robot", "{}", "--out", "{out}/b.json"],
    ),
    (
        optimize.main,
        "sweep",
        ["--sweep", "{}", "--out", "{out}", "--executor", "serial", "--quiet"],
    ),
    (report.main, "solution", ["--solution", "{}", "--out", "{out}", "--candidates", "0"]),
    (
        report.main,
        "robot",
        ["--solution", SOLUTION, "--robot", "{}", "--out", "{out}", "--candidates", "0"],
    ),
    (
        report.main,
        "checkpoint",
        ["--run", "{run}", "--population", "{}", "--out", "{out}", "--candidates", "0"],
    ),
    (
        bound.main,
        "solution",
        ["--objective", "angle", "--iterations", "1", "--solution", "{}", "--out", "{out}"],
    ),
    (
        bound.main,
        "points",
        ["--objective", "angle", "--iterations", "1", "--points", "{}", "--out", "{out}"],
    ),
]
IDS = [f"{m.__module__.rsplit('.', 1)[-1]}-{kind}" for m, kind, _ in COMMANDS]


def _argv(template, path, sandbox, run_dir=None):
    out = sandbox / "out"
    return [
        str(a).replace("{}", str(path)).replace("{out}", str(out)).replace("{run}", str(run_dir))
        for a in template
    ]


@pytest.mark.slow
@pytest.mark.parametrize("main, kind, template", COMMANDS, ids=IDS)
def test_hostile_files_are_refused_in_one_line(
    main, kind, template, sandbox, capfd, run_folder, request
):
    suffix = ".json" if KINDS[kind][1] == "json" else ".toml"

    @BATTERY
    @given(data=hostile_text(kind))
    def battery(data):
        path = sandbox / f"hostile{suffix}"
        path.write_bytes(data)
        before = _snapshot(sandbox)
        assert_refused(main, _argv(template, path, sandbox, run_folder), capfd, sandbox, before)

    battery()


def _special(sandbox: Path, what: str) -> Path:
    path = sandbox / f"special-{what}"
    if what == "fifo":
        os.mkfifo(path)
    elif what == "folder":
        path.mkdir()
    elif what == "missing":
        pass
    else:
        os.symlink(
            {"zero": "/dev/zero", "urandom": "/dev/urandom", "null": "/dev/null"}[what], path
        )
    return path


SPECIAL = ("zero", "urandom", "null", "fifo", "folder", "missing")


@pytest.mark.parametrize("what", SPECIAL)
@pytest.mark.parametrize("main, kind, template", COMMANDS, ids=IDS)
def test_special_files_are_refused(main, kind, template, what, sandbox, capfd, run_folder):
    """A device, a FIFO (which would block a plain open), a symlink to either, a folder or nothing at all."""
    path = _special(sandbox, what)
    before = _snapshot(sandbox)
    err = assert_refused(main, _argv(template, path, sandbox, run_folder), capfd, sandbox, before)
    assert str(path) in err


@pytest.mark.parametrize("name, kind", [("summary.json", "summary"), ("cycle.mcap", "recording")])
def test_a_hostile_run_folder_is_refused(name, kind, sandbox, capfd, run_folder):
    """energy-report --run on a run folder whose summary or recording is damaged or replaced."""
    import shutil

    summary = json.loads((run_folder / "summary.json").read_text())
    variants = [b"", b"\x00\xff" * 50, (run_folder / name).read_bytes()[:200]]
    if kind == "summary":
        variants += [
            to_json(Dup(summary)).encode(),
            to_json({**summary, "segments": [1, 2]}).encode(),
            to_json({**summary, "points": "x"}).encode(),
            to_json({**summary, "totals": Huge(401)}).encode(),
        ]
    variants += ["zero", "fifo"]
    for i, variant in enumerate(variants):
        folder = sandbox / f"run{i}"
        shutil.copytree(run_folder, folder)
        (folder / name).unlink()
        if isinstance(variant, bytes):
            (folder / name).write_bytes(variant)
        elif variant == "fifo":
            os.mkfifo(folder / name)
        else:
            os.symlink("/dev/zero", folder / name)
        before = _snapshot(sandbox)
        assert_refused(report.main, ["--run", folder, "--candidates", "0"], capfd, sandbox, before)


# -- the issue's cases, one by one ---------------------------------------------------------------------


def _robot_text(old: str, new: str) -> str:
    text = DEFAULT_ROBOT_PATH.read_text()
    assert re.search(old, text, flags=re.MULTILINE), old
    return re.sub(old, new, text, count=1, flags=re.MULTILINE)


def _without_tables(name: str) -> str:
    """The robot file without its [[name]] / [name] tables (each runs to the next header)."""
    return re.sub(
        rf"^\[\[?{name}\]\]?\n(?:(?!\[).*\n)*",
        "",
        DEFAULT_ROBOT_PATH.read_text(),
        flags=re.MULTILINE,
    )


ROBOT_CASES = {
    "joints = 5": (
        "joints = 5\n" + _without_tables("joints"),
        "expected 6 [[joints]] tables, found 5",
    ),
    "joints = [1..6]": (
        "joints = [1, 2, 3, 4, 5, 6]\n" + _without_tables("joints"),
        "entries that are not tables",
    ),
    "links = [1..6]": (
        "links = [1, 2, 3, 4, 5, 6]\n" + _without_tables("links"),
        "entries that are not tables",
    ),
    "payload = 5": (
        "payload = 5\n" + _without_tables("payload"),
        "expected a table [payload], found 5",
    ),
    "401-digit R1_m": (
        _robot_text(r"^R1_m = .*$", "R1_m = " + "9" * 401),
        "more than 40 digits at kinematics.R1_m",
    ),
    "5000-digit R1_m": (_robot_text(r"^R1_m = .*$", "R1_m = " + "9" * 5000), "not valid TOML"),
    "R1_m = 1e300": (_robot_text(r"^R1_m = .*$", "R1_m = 1e300"), "R1_m: expected <= 10"),
    "energy 1e308": (
        _robot_text(r"^energy_Ws_per_deg = 31.1$", "energy_Ws_per_deg = 1e308"),
        "energy_Ws_per_deg: expected <=",
    ),
    'link name <a&"b>': (
        _robot_text(r'^name = "link2"', r'name = "<a&\"b>"'),
        "is not a plain identifier",
    ),
    "repeated joint name": (
        _robot_text(r'^name = "theta"', 'name = "omega"'),
        "name 'omega' is used twice",
    ),
    "joint named like a link": (
        _robot_text(r'^name = "theta"', 'name = "link1"'),
        "name 'link1' is used twice",
    ),
    "link named payload": (
        _robot_text(r'^name = "link6"', 'name = "payload"'),
        "name 'payload' is reserved",
    ),
    "robot name with --": (
        _robot_text(r'^name = "abb-irb6400fhd"', 'name = "a--b"'),
        "not a plain identifier",
    ),
}


@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_the_issues_robot_files(case, sandbox, capfd):
    text, message = ROBOT_CASES[case]
    path = sandbox / "robot.toml"
    path.write_text(text)
    before = _snapshot(sandbox)
    for main, argv in (
        (evaluate.main, ["--solution", SOLUTION, "--robot", path]),
        (simulate.main, ["--solution", SOLUTION, "--robot", path, "--out", sandbox / "out"]),
    ):
        err = assert_refused(main, argv, capfd, sandbox, before)
        assert message in err, err


SOLUTION_CASES = {
    "401-digit joint": (lambda t: t.replace("-0.489", "9" * 401, 1), "an integer of 401 digits"),
    "5000-digit joint": (lambda t: t.replace("-0.489", "9" * 5000, 1), "an integer of 5000 digits"),
    "points at 1e300": (
        lambda t: t.replace("2.25", "1e300", 1),
        "is 1e+300, expected within +-100",
    ),
    "format twice": (
        lambda t: t.replace("{", '{"format": "gaik-sim/solution@1",', 1),
        "duplicate key 'format'",
    ),
    "joints_rad twice": (
        lambda t: t.replace('"joints_rad":', '"joints_rad": [], "joints_rad":', 1),
        "duplicate key 'joints_rad'",
    ),
    "NaN joint": (lambda t: t.replace("-0.489", "NaN", 1), "is nan, expected a finite number"),
}


@pytest.mark.parametrize("case", sorted(SOLUTION_CASES))
def test_the_issues_solution_files(case, sandbox, capfd):
    mutate, message = SOLUTION_CASES[case]
    path = sandbox / "solution.json"
    path.write_text(mutate(SOLUTION.read_text()))
    assert path.read_text() != SOLUTION.read_text()
    before = _snapshot(sandbox)
    for main in (evaluate.main, simulate.main):
        err = assert_refused(
            main,
            ["--solution", path, "--out", sandbox / "out"]
            if main is simulate.main
            else ["--solution", path],
            capfd,
            sandbox,
            before,
        )
        assert message in err, err


def test_reads_are_bounded_and_regular_files_only(tmp_path):
    big = tmp_path / "big.json"
    with big.open("wb") as fh:
        fh.truncate(MAX_INPUT_BYTES + 1)  # sparse: no disk used
    with pytest.raises(InputError, match=f"holds at most {MAX_INPUT_BYTES}"):
        read_input_bytes(big, "solution file")
    os.mkfifo(tmp_path / "fifo")
    # and returns at once: no writer needed
    with pytest.raises(InputError, match="not a regular file"):
        read_json(tmp_path / "fifo", "solution file")
    with pytest.raises(InputError, match="not a regular file"):
        read_input_bytes("/dev/zero")


def test_a_failed_or_killed_run_folder_leaves_nothing_under_its_name(tmp_path):
    final = tmp_path / "run"
    with pytest.raises(RuntimeError), staged_folder(final) as stage:
        (stage / "cycle.mcap").write_bytes(b"x")
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []
    with staged_folder(final, last=("summary.json",)) as stage:
        (stage / "summary.json").write_text("{}")
        (stage / "cycle.mcap").write_text("m")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert sorted(p.name for p in final.iterdir()) == ["cycle.mcap", "summary.json"]
    # an existing folder: files replaced one by one, others kept
    (final / "keep.txt").write_text("k")
    with staged_folder(final, last=("summary.json",)) as stage:
        (stage / "summary.json").write_text("{1}")
    assert (final / "summary.json").read_text() == "{1}" and (final / "keep.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.slow
def test_a_killed_simulate_cycle_leaves_no_run_folder(tmp_path):
    """SIGKILL while the report is being written: the run folder does not exist, only a hidden
    `.run.partial-*` folder beside it does (no `.summary.json.*.tmp` inside a run folder)."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gaik_sim.cli.simulate",
            "--solution",
            str(SOLUTION),
            "--out",
            str(out),
            "--report",
            "--report-candidates",
            "200",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if any(p.name == "cycle.mcap" for p in tmp_path.glob(".run.partial-*/*")):
                break
            time.sleep(0.02)
        assert proc.poll() is None, "finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not out.exists()
    assert [p.name.startswith(f".run.partial-{proc.pid}-") for p in tmp_path.iterdir()] == [True]
    # The next run into the same folder removes what the killed one left.
    assert simulate.main(["--solution", str(SOLUTION), "--out", str(out), "--no-mcap"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_mujoco_warnings_stay_off_stderr_and_disk(sandbox, capfd):
    """A MuJoCo warning before an error: still one stderr line, and no MUJOCO_LOG.TXT in the working folder."""
    import mujoco

    import gaik_sim.model.mjcf  # noqa: F401 - installs the warning collector

    def body(argv):
        mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><body pos="0 0 nan"><geom size="1"/></body></worldbody></mujoco>'
        )
        raise InputError("bad input")

    before = _snapshot(sandbox)
    assert_refused(lambda argv: run(body, argv, "cmd"), [], capfd, sandbox, before)

    def ok(argv):
        mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><body pos="0 0 nan"><geom size="1"/></body></worldbody></mujoco>'
        )
        return 0

    code, _, err = call(lambda argv: run(ok, argv, "cmd"), [], capfd)
    assert (
        code == 0
        and err
        == "cmd: note: MuJoCo warned 1 time(s), first: XML contains a 'NaN'. Please check it carefully.\n"
    )
    assert _snapshot(sandbox) == before


def test_a_cell_above_the_base_simulates(robot, tmp_path, capfd):
    """Points all above the base once made the scene's pedestal negative and simulate-cycle fail."""
    from gaik_sim.kinematics.inverse import nearest_reachable
    from gaik_sim.solution import save_solution, solution_document

    points = np.array([[1.6, 0.2, 0.3], [1.5, -0.4, 0.6], [1.4, 0.5, 1.0]])
    q, _, distance = nearest_reachable(robot, points, seeds=8, rng=0)
    assert distance.max() < 1e-6
    path = save_solution(
        tmp_path / "above.json",
        solution_document(robot, q, points, objective=None, formulation=None),
    )
    code, _, err = call(simulate.main, ["--solution", path, "--out", tmp_path / "run"], capfd)
    assert code == 0, err
    assert (tmp_path / "run" / "summary.json").is_file() and (
        tmp_path / "run" / "cycle.mcap"
    ).is_file()


@pytest.mark.slow
def test_a_hostile_file_among_the_compared_solutions_is_refused(sandbox, capfd):
    """energy-report loads the side-by-side solutions while it builds the page: a bad one fails the
    report and leaves no half-written output (the page is staged), and with --solution no run folder."""
    folder = sandbox / "solutions"
    folder.mkdir()
    (folder / "paper-time.json").write_text(SOLUTION.read_text().replace("{", '{"format": "x",', 1))
    before = _snapshot(sandbox)
    argv = [
        "--solution",
        SOLUTION,
        "--out",
        sandbox / "out",
        "--solutions-dir",
        folder,
        "--candidates",
        "0",
    ]
    err = assert_refused(report.main, argv, capfd, sandbox, before)
    assert "duplicate key 'format'" in err


def test_a_file_name_with_a_line_break_still_gives_one_line(sandbox, capfd):
    path = sandbox / "two\nlines.json"
    before = _snapshot(sandbox)
    err = assert_refused(evaluate.main, ["--solution", path], capfd, sandbox, before)
    assert "two | lines.json: solution file not found" in err


@pytest.fixture(scope="module")
def checkpoint_run(tmp_path_factory) -> Path:
    """A real 2-generation optimize-cycle output folder (best.json and its checkpoint)."""
    out = tmp_path_factory.mktemp("opt") / "best.json"
    assert (
        optimize.main(["--objective", "time", "--generations", "2", "--out", str(out), "--quiet"])
        == 0
    )
    return out


@pytest.mark.parametrize("variant", ["truncated", "duplicate", "huge", "binary", "zero", "fifo"])
def test_a_damaged_checkpoint_is_refused_on_resume(variant, sandbox, capfd, checkpoint_run):
    """optimize-cycle --resume on a checkpoint damaged below its semantics (what the JSON reader refuses)."""
    import shutil

    for path in checkpoint_run.parent.iterdir():
        shutil.copy(path, sandbox / path.name)
    checkpoint = next(sandbox.glob("*checkpoint.json"))
    text = checkpoint.read_text()
    checkpoint.unlink()
    if variant in ("zero", "fifo"):
        os.symlink("/dev/zero", checkpoint) if variant == "zero" else os.mkfifo(checkpoint)
    else:
        checkpoint.write_bytes(
            {
                "truncated": text[: len(text) // 2].encode(),
                "duplicate": text.replace("{", '{"format": "x",', 1).encode(),
                "huge": text.replace("{", '{"x": ' + "9" * 5000 + ",", 1).encode(),
                "binary": bytes(range(256)),
            }[variant]
        )
    before = _snapshot(sandbox)
    err = assert_refused(
        optimize.main,
        [
            "--objective",
            "time",
            "--generations",
            "4",
            "--out",
            sandbox / "best.json",
            "--resume",
            "--quiet",
        ],
        capfd,
        sandbox,
        before,
    )
    assert checkpoint.name in err


@pytest.fixture(scope="module")
def bound_file(tmp_path_factory) -> Path:
    """A real one-iteration bound-cycle output (bound.json) for --resume."""
    out = tmp_path_factory.mktemp("bound") / "bound.json"
    assert (
        bound.main(["--objective", "angle", "--iterations", "1", "--out", str(out), "--quiet"]) == 0
    )
    return out


def _damaged_bound(text: str, variant: str) -> bytes:
    doc = json.loads(text)
    if variant == "reversed-cell":
        doc["cells"][0][0] = doc["cells"][0][0][::-1]
    elif variant == "cells-of-9-points":
        doc["cells"] = doc["cells"][:9]
    elif variant == "cell-of-3":
        doc["cells"][0][0] = doc["cells"][0][0][:3]
    elif variant == "no-cells":
        del doc["cells"]
    elif variant == "other-best-known":
        doc["best_known"]["value"] = 21.0
    elif variant == "other-format":
        doc["format"] = "gaik-sim/solution@1"
    elif variant == "time-as-text":
        doc["time"]["wall_s"] = "ten"
    else:
        return {
            "truncated": text[: len(text) // 2].encode(),
            "duplicate": text.replace("{", '{"format": "x",', 1).encode(),
            "huge": text.replace("{", '{"x": ' + "9" * 5000 + ",", 1).encode(),
            "binary": bytes(range(256)),
        }[variant]
    return json.dumps(doc).encode()


@pytest.mark.slow
@pytest.mark.parametrize(
    "variant",
    [
        "truncated",
        "duplicate",
        "huge",
        "binary",
        "zero",
        "fifo",
        "reversed-cell",
        "cells-of-9-points",
        "cell-of-3",
        "no-cells",
        "other-best-known",
        "other-format",
        "time-as-text",
    ],
)
def test_a_damaged_bound_file_is_refused_on_resume(variant, sandbox, capfd, bound_file):
    """bound-cycle --resume on a bound.json damaged (unreadable, or read but not a state to continue): refused, and
    the file is left as it was."""
    path = sandbox / "bound.json"
    if variant in ("zero", "fifo"):
        os.symlink("/dev/zero", path) if variant == "zero" else os.mkfifo(path)
        content = None
    else:
        content = _damaged_bound(bound_file.read_text(), variant)
        path.write_bytes(content)
    before = _snapshot(sandbox)
    err = assert_refused(
        bound.main,
        ["--objective", "angle", "--iterations", "1", "--out", path, "--resume", "--quiet"],
        capfd,
        sandbox,
        before,
    )
    assert path.name in err
    assert content is None or path.read_bytes() == content


# infeasible: misses the points
@pytest.mark.parametrize(
    "argv",
    [
        ["--objective", "distance"],
        ["--objective", "Angle"],
        ["--time-limit", "-1"],
        ["--time-limit", "0"],
        ["--time-limit", "nan"],
        ["--iterations", "0"],
        ["--iterations", "-3"],
        ["--resume"],
        ["--frobnicate"],
        [
            "--solution",
            str(MODELS_DIR / "solutions" / "paper-angle.json"),
        ],
    ],
    ids=" ".join,
)
def test_bound_cycle_refuses_bad_options(argv, sandbox, capfd):
    before = _snapshot(sandbox)
    full = (
        (["--objective", "angle"] if "--objective" not in argv else [])
        + argv
        + ["--out", sandbox / "b.json"]
    )
    assert_refused(bound.main, full, capfd, sandbox, before)


@pytest.mark.parametrize(
    "main, argv",
    [
        (simulate.main, ["--timestep", "1e-300"]),  # ValueError: maximum allowed size exceeded
        (simulate.main, ["--sample-rate", "1e-300"]),  # IndexError in the sampling
        (simulate.main, ["--mcap-rate", "1e-300"]),  # TypeError in the decimation
        (simulate.main, ["--report", "--report-candidates", "1000000000"]),
        (report.main, ["--candidates", "1000000000000"]),  # 5 PiB of random wrists
        (report.main, ["--timestep", "1e-300"]),
        (report.main, ["--seed", str(2**64)]),
        (report.main, ["--uncertainty", "1000000"]),  # a million robots, each with its simulator
        (report.main, ["--uncertainty", "-1"]),
        (report.main, ["--uncertainty-candidates", "1000000000000"]),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else v.__module__.rsplit(".", 1)[-1],
)
def test_option_values_that_used_to_fail_at_run_time(main, argv, sandbox, capfd):
    before = _snapshot(sandbox)
    assert_refused(
        main, ["--solution", SOLUTION, "--out", sandbox / "out"] + argv, capfd, sandbox, before
    )
