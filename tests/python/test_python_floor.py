"""pyproject's requires-python matches the code: every Python file of the project parses with the
floor's grammar, and no standard-library module or name newer than the floor is imported (a table
of what 3.11 and 3.12 added that a project like this would reach for: tomllib is the one it uses)."""
import ast
import pathlib
import re
import tomllib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
SOURCE_DIRS = ("python", "tools", "examples", "tests/python")

# (module, name or None for the module itself) -> the Python version that added it
NEWER_STDLIB = {
    ("tomllib", None): (3, 11),
    ("typing", "Self"): (3, 11), ("typing", "LiteralString"): (3, 11), ("typing", "Never"): (3, 11),
    ("typing", "assert_never"): (3, 11), ("typing", "reveal_type"): (3, 11), ("typing", "Required"): (3, 11),
    ("typing", "NotRequired"): (3, 11), ("enum", "StrEnum"): (3, 11), ("datetime", "UTC"): (3, 11),
    ("asyncio", "TaskGroup"): (3, 11), ("asyncio", "timeout"): (3, 11), ("wsgiref", "types"): (3, 11),
    ("typing", "override"): (3, 12), ("itertools", "batched"): (3, 12), ("pathlib", "UnsupportedOperation"): (3, 13),
}


def python_floor(pyproject_text: str) -> tuple:
    spec = tomllib.loads(pyproject_text)["project"]["requires-python"]
    m = re.fullmatch(r"\s*>=\s*(\d+)\.(\d+)\s*", spec)
    assert m, f"requires-python {spec!r}: expected '>=X.Y'"
    return int(m.group(1)), int(m.group(2))


def too_new(source: str, floor: tuple, name: str = "<source>") -> list:
    """What in `source` needs a newer Python than `floor`: its grammar, or an import from NEWER_STDLIB."""
    try:
        tree = ast.parse(source, filename=name, feature_version=floor)
    except SyntaxError as e:
        return [f"{name}:{e.lineno}: syntax newer than {floor[0]}.{floor[1]}: {e.msg}"]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            used = [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            used = [(node.module, None)] + [(node.module, a.name) for a in node.names]
        else:
            continue
        for key in used:
            if key in NEWER_STDLIB and NEWER_STDLIB[key] > floor:
                v = NEWER_STDLIB[key]
                what = key[0] if key[1] is None else f"{key[0]}.{key[1]}"
                found.append(f"{name}:{node.lineno}: {what} needs Python {v[0]}.{v[1]}")
    return found


def project_sources():
    for d in SOURCE_DIRS:
        yield from sorted((REPO_ROOT / d).rglob("*.py"))


def test_the_code_runs_on_the_declared_floor():
    floor = python_floor((REPO_ROOT / "pyproject.toml").read_text())
    problems = []
    for path in project_sources():
        problems += too_new(path.read_text(), floor, str(path.relative_to(REPO_ROOT)))
    assert not problems, f"requires-python >={floor[0]}.{floor[1]}, but:\n" + "\n".join(problems)


@pytest.mark.parametrize("source, floor, expect", [
    ("import tomllib\n", (3, 10), "tomllib needs Python 3.11"),
    ("from typing import Self\n", (3, 10), "typing.Self needs Python 3.11"),
    ("try:\n    pass\nexcept* ValueError:\n    pass\n", (3, 10), "syntax newer than 3.10"),
    ("from itertools import batched\n", (3, 11), "itertools.batched needs Python 3.12"),
])
def test_the_check_finds_what_the_floor_lacks(source, floor, expect):
    found = too_new(source, floor)
    assert found and expect in found[0]
    assert too_new(source, (3, 12)) == []  # the same source is fine on a new enough floor


def test_the_floor_is_read_exactly():
    assert python_floor('[project]\nrequires-python = ">=3.11"\n') == (3, 11)
    with pytest.raises(AssertionError, match="expected '>=X.Y'"):
        python_floor('[project]\nrequires-python = "~=3.11"\n')
