"""numba's on-disk kernel cache, stamped with the whole package's source instead of one file's.

numba keys a cached kernel on the modification time and size of the file that defines it, but a kernel
compiles in the kernels it calls from other files (`search.ga_batch` those of `search.ga_kernels` and
`kinematics.compiled`, `bound.ring` `bound.polar`'s): a change to a callee's file alone would leave the
caller's cached machine code stale, a GA that no longer matches its source or a bound computed by code
that was changed. `stamp_kernels(root)` makes every kernel defined under `root` carry a hash of all of
root's `.py` files, so any change there recompiles them (in place: numba rewrites an index whose stamp
differs). Every module of the package that defines a cached kernel imports this one first
(tests/test_layout.py checks it); importing it stamps the package.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching


def _numba(name: str):
    """numba's caching class `name` (the locators are public in numba 0.68, underscored in 0.60)."""
    return getattr(caching, name, None) or getattr(caching, "_" + name)


CacheImpl = _numba("CacheImpl")

__all__ = ["PACKAGE_DIR", "source_stamp", "stamp_kernels"]

PACKAGE_DIR = Path(__file__).resolve().parent


def source_stamp(root: Path) -> str:
    """SHA-256 [hex] of every .py file under `root`: their paths relative to it and their bytes."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def stamp_kernels(root: Path) -> None:
    """Stamp the cache of every kernel defined under `root` from now on with `source_stamp(root)`
    (NUMBA_CACHE_DIR, the source tree's __pycache__ or the user's cache, numba's order; once per root)."""
    root = Path(root).resolve()
    if any(getattr(cls, "root", None) == root for cls in CacheImpl._locator_classes):
        return
    stamp = source_stamp(root)

    def stamped(base):
        def from_function(cls, py_func, py_file):
            if not Path(py_file).resolve().is_relative_to(root):
                return None
            return super(cls, cls).from_function(py_func, py_file)

        return type(
            f"Stamped{base.__name__}",
            (base,),
            {
                "root": root,
                "get_source_stamp": lambda self: stamp,
                "from_function": classmethod(from_function),
            },
        )

    bases = tuple(
        _numba(n)
        for n in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    )
    CacheImpl._locator_classes[:0] = [stamped(b) for b in bases]


stamp_kernels(PACKAGE_DIR)
