"""Where WakeSteer's built parts are — the one module that knows.

The simulator, the controller, the policy tool, the C++ tools and libwake's shared library come
from, in this order:
1. `$WAKESTEER_BUILD_DIR`, a CMake build tree (the launcher `tools/wakesteer` sets it, and a test
   may point it at another build, e.g. the sanitizer build);
2. the build tree of an editable install (`pip install -e .` records it in `_build.py`), so a
   `tools/wakesteer build` after an edit is seen without reinstalling;
3. the package's own `bin/` and `lib/` (an installed wheel, `pip install .`).
The generated message types are the installed package `wakesteer_msgs` (the generated code
imports itself by that top-level name).
"""
from __future__ import annotations

import os
import pathlib
from typing import Optional

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1]  # wakesteer/: bin/ and lib/ of a wheel

# Each binary's place in a CMake build tree (relative to its root); a wheel has them all in bin/.
_BUILD_TREE_PATHS = {
    "wakesteer-sim": "simulator/process/wakesteer-sim",
    "wakesteer-controller": "controller/process/wakesteer-controller",
    "wakesteer-policy-tool": "controller/policy/wakesteer-policy-tool",
    "wakesteer-bench-wake": "tools/wakesteer-bench-wake",
    "wakesteer-bench-sim": "tools/wakesteer-bench-sim",
    "wakesteer-bench-mpc": "tools/wakesteer-bench-mpc",
    "wakesteer-bench-sign": "tools/wakesteer-bench-sign",
    "wakesteer-mpc-cost": "tools/wakesteer-mpc-cost",
    "wakesteer-steady-yaw": "tools/wakesteer-steady-yaw",
}
_LIBWAKE_IN_BUILD_TREE = "libwake/libwake.so"


def _installed_build_info() -> tuple[Optional[pathlib.Path], pathlib.Path]:
    """(the build tree of an editable install or None, the folder the install put bin/ lib/ in)."""
    try:
        from wakesteer import _build  # written by CMake at install time (CMakeLists.txt, SKBUILD)
    except ImportError:
        return None, PACKAGE_DIR
    installed_dir = pathlib.Path(_build.__file__).resolve().parent
    tree = pathlib.Path(_build.BUILD_DIR) if _build.EDITABLE else None
    return (tree if tree is not None and tree.is_dir() else None), installed_dir


def build_dir() -> Optional[pathlib.Path]:
    """The CMake build tree in use, or None for an installed wheel (binaries in the package)."""
    env = os.environ.get("WAKESTEER_BUILD_DIR")
    if env:
        return pathlib.Path(env).resolve()
    return _installed_build_info()[0]


def binary(name: str, build_tree: Optional[pathlib.Path] = None) -> pathlib.Path:
    """The path of one of the project's executables (`wakesteer-sim`, `wakesteer-controller`, ...),
    from `build_tree` when given (another build, e.g. the sanitizer's). Raises FileNotFoundError
    naming where it looked and how to build it."""
    if name not in _BUILD_TREE_PATHS:
        raise ValueError(f"unknown WakeSteer binary {name!r} (known: {', '.join(sorted(_BUILD_TREE_PATHS))})")
    tree = pathlib.Path(build_tree) if build_tree is not None else build_dir()
    path = tree / _BUILD_TREE_PATHS[name] if tree is not None else _installed_build_info()[1] / "bin" / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} missing: build it with `tools/wakesteer build` "
                                f"(or reinstall the package: `pip install .`)")
    return path


def libwake_library() -> pathlib.Path:
    """libwake's shared library ($LIBWAKE_LIBRARY overrides)."""
    env = os.environ.get("LIBWAKE_LIBRARY")
    if env:
        return pathlib.Path(env)
    tree = build_dir()
    if tree is not None:
        return tree / _LIBWAKE_IN_BUILD_TREE
    lib_dir = _installed_build_info()[1] / "lib"
    found = sorted(lib_dir.glob("libwake.so*"), key=lambda p: len(p.name))  # libwake.so.0 before .so.0.2.0
    return found[0] if found else lib_dir / "libwake.so.0"


def describe() -> dict:
    """What this installation uses (printed by `python -m wakesteer`)."""
    import wakesteer_msgs
    tree = build_dir()
    return {"package": str(PACKAGE_DIR), "build_dir": str(tree) if tree else None,
            "binaries": {n: str(_safe(binary, n)) for n in sorted(_BUILD_TREE_PATHS)},
            "libwake": str(libwake_library()), "messages": str(pathlib.Path(wakesteer_msgs.__file__).parent)}


def _safe(fn, arg):
    try:
        return fn(arg)
    except FileNotFoundError as e:
        return f"missing ({e})"
