"""The package's shape: no import cycle between its modules, no private name imported across modules,
no module over MAX_LINES lines, and the public face of `gaik_sim` importable by name."""

import ast
import re
from pathlib import Path

import pytest

import gaik_sim

PACKAGE = Path(gaik_sim.__file__).parent
MAX_LINES = 500


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> list[tuple[str, list[str]]]:
    """(module imported, names taken) of every import in a module, function-level ones included."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [a.name for a in node.names]
            for n in names:  # `from . import x` imports the module x
                if f"{target}.{n}" in MODULES:
                    out.append((f"{target}.{n}", []))
            out.append((target, names))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return [(t, n) for t, n in out if t in MODULES]


@pytest.mark.slow
def test_no_import_cycle():
    graph = {m: sorted({t for t, _ in _imports(m, p)} - {m}) for m, p in MODULES.items()}
    # A package's __init__ importing its own submodules is how it re-exports them, not a cycle.
    graph = {m: [t for t in ts if not t.startswith(m + ".")] for m, ts in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in graph[m]:
            if state.get(t) == 1:
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(t) :] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m)


def test_no_private_name_is_imported_across_modules():
    private = [
        f"{m}: {t}.{n}"
        for m, p in MODULES.items()
        for t, names in _imports(m, p)
        for n in names
        if n.startswith("_") and not n.startswith("__")
    ]
    assert not private, private


def test_no_module_is_longer_than_the_limit():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long


@pytest.mark.parametrize("name", gaik_sim.__all__)
def test_the_public_face_resolves(name):
    assert getattr(gaik_sim, name) is not None
    assert name in dir(gaik_sim)


def test_the_docs_name_only_files_that_exist():
    """Every package, test, script or example path the README and docs/ name is in the tree."""
    root = PACKAGE.parent
    pages = [
        root / "README.md",
        root / "models" / "README.md",
        *sorted((root / "docs").glob("*.md")),
    ]
    pattern = re.compile(r"\b(?:gaik_sim|tests|scripts|examples)/[A-Za-z0-9_/]+\.py\b")
    missing = {
        (p.name, m)
        for p in pages
        for m in pattern.findall(p.read_text())
        if not (root / m).is_file()
    }
    assert not missing, sorted(missing)


def test_every_module_with_cached_kernels_imports_the_package_stamp():
    """gaik_sim.kernel_cache must be imported before a module's kernels are decorated, or their cache
    is stamped with their own file only (stale after a change to a callee's file)."""
    missing = [
        str(path.relative_to(PACKAGE))
        for path in sorted(PACKAGE.rglob("*.py"))
        if "cache=True" in path.read_text()
        and path.name != "kernel_cache.py"
        and "import kernel_cache" not in path.read_text()
    ]
    assert not missing
