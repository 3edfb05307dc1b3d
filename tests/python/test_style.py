"""The style the project keeps, checked by the test command: ruff (its settings: pyproject.toml
[tool.ruff]) on the Python, clang-format (.clang-format) on every tracked C/C++ file but those laid
out by hand before it (tests/style/clang_format_pending.txt, a list that only shrinks), and comments
that say why rather than when (no issue numbers in code, configs or tests). Each check is shown to
fail on a deliberately bad file."""
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
PENDING = REPO_ROOT / "tests" / "style" / "clang_format_pending.txt"
CLANG_FORMAT_CONFIG = REPO_ROOT / ".clang-format"


def _clang_format():
    exe = pathlib.Path(sys.executable).parent / "clang-format"  # the test extra's (pyproject.toml)
    found = str(exe) if exe.is_file() else shutil.which("clang-format")
    if found is None:
        pytest.fail("no clang-format: `tools/wakesteer setup` installs it (the package's test extra)")
    return found


def _ruff(*args, cwd=REPO_ROOT):
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def _unformatted(paths):
    """The files among paths (relative to the repository, or absolute) that clang-format would change
    with the project's .clang-format, as given: one run over all, its violations name the files."""
    paths = [str(p) for p in paths]
    r = subprocess.run([_clang_format(), f"--style=file:{CLANG_FORMAT_CONFIG}", "--dry-run", "-Werror", *paths],
                       cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    named = set(re.findall(r"^(.+?):\d+:\d+: error: code should be clang-formatted", r.stderr, flags=re.M))
    assert r.returncode == (1 if named else 0), r.stderr[-2000:]  # no other failure (a bad config, a missing file)
    return [p for p in paths if p in named]


def _c_cpp_files():
    out = subprocess.run(["git", "ls-files", "*.c", "*.h", "*.cpp", "*.hpp"], cwd=REPO_ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    assert len(out) > 50, out
    return out


def _pending():
    return [line.strip() for line in PENDING.read_text().splitlines() if line.strip() and not line.startswith("#")]


def test_python_passes_ruff():
    r = _ruff("check", "--no-cache", ".")
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_finds_a_bad_file(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n\n\ndef f(x=[]):\n    return x\n")
    r = _ruff("check", "--no-cache", "--config", str(REPO_ROOT / "pyproject.toml"), str(bad), cwd=tmp_path)
    assert r.returncode == 1 and "F401" in r.stdout and "B006" in r.stdout, r.stdout + r.stderr


def test_c_cpp_files_pass_clang_format():
    pending = set(_pending())
    checked = [f for f in _c_cpp_files() if f not in pending]
    assert len(checked) >= 30
    bad = _unformatted(checked)
    assert not bad, "not laid out as .clang-format says (clang-format -i FILE):\n" + "\n".join(bad)


def test_the_pending_list_only_shrinks():
    """Every listed file exists and still fails: one that passes comes off the list, so it stays checked."""
    pending, tracked = _pending(), set(_c_cpp_files())
    assert len(pending) == len(set(pending)), "listed twice"
    assert not [f for f in pending if f not in tracked], "listed but not tracked"
    passing = sorted(set(pending) - set(_unformatted(pending)))
    assert not passing, "formatted now: take them off tests/style/clang_format_pending.txt:\n" + "\n".join(passing)


def test_clang_format_finds_a_bad_file(tmp_path):
    bad = tmp_path / "bad.cpp"
    bad.write_text("int  main( ){int *p=0;return p==0 ?0:1;}\n")
    good = tmp_path / "good.cpp"
    good.write_text("int main() {\n  int *p = 0;\n  return p == 0 ? 0 : 1;\n}\n")
    assert _unformatted([bad, good]) == [str(bad)]


# A comment, docstring or config note that cites an issue ("(issue 4)", "issue 16: ...") instead of
# the reason. docs/ and the READMEs may tell the history; the code says why.
ISSUE_CITATION = re.compile(r"\bissues? #?[0-9]+", re.IGNORECASE)
# A fixture case's name, recorded in tests/data/mpc_cost_cases.json: renaming it means regenerating.
ISSUE_CITATION_DATA = {("tools/fixtures/gen_mpc_fixtures.py", 'add("issue 4 example line"')}


def issue_citations(text: str, name: str) -> list:
    return [f"{name}:{i}: {line.strip()}" for i, line in enumerate(text.splitlines(), 1)
            if ISSUE_CITATION.search(line) and not any(name == f and mark in line for f, mark in ISSUE_CITATION_DATA)]


def test_no_issue_numbers_in_code_configs_or_tests():
    files = subprocess.run(["git", "ls-files"], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout.split()
    code = [f for f in files if not f.startswith("docs/") and not f.endswith((".md", ".json"))
            and f != "tests/python/test_style.py"]
    assert len(code) > 200
    found = []
    for f in code:
        try:
            found += issue_citations((REPO_ROOT / f).read_text(encoding="utf-8"), f)
        except (UnicodeDecodeError, FileNotFoundError):  # binaries (policy files, pictures)
            pass
    assert not found, "say why, not which issue:\n" + "\n".join(found)


def test_the_issue_check_finds_a_citation():
    assert issue_citations("x = 1  # the sum (issue 4)\n", "a.py") and issue_citations("// Issue 16: lut\n", "a.cpp")
    assert not issue_citations("x = 1  # the sum of the powers\n", "a.py")
