"""docs/results/README.md is the index its reports give (tools/docs/results_index.py): every JSON
report under docs/results/<question>/ has `what` and `command`, and the index on disk is current."""
import json
import subprocess
import sys

from conftest import REPO_ROOT

TOOL = REPO_ROOT / "tools" / "docs" / "results_index.py"


def _run(*args):
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True, timeout=60)


def test_the_index_is_current():
    proc = _run("--check")
    assert proc.returncode == 0, proc.stderr


def test_every_report_says_what_and_how():
    reports = sorted((REPO_ROOT / "docs" / "results").glob("*/*.json"))
    assert len(reports) >= 30
    for path in reports:
        data = json.loads(path.read_text())
        assert isinstance(data.get("what"), str) and data["what"].strip(), path
        assert isinstance(data.get("command"), str) and data["command"].strip(), path


def test_the_check_finds_a_stale_index_and_a_report_without_fields(tmp_path):
    (tmp_path / "benchmark").mkdir()
    (tmp_path / "benchmark" / "a.json").write_text(json.dumps({"what": "a", "command": "tools/wakesteer benchmark"}))
    assert _run("--results-dir", str(tmp_path), "--check").returncode == 1  # no index yet
    assert _run("--results-dir", str(tmp_path)).returncode == 0
    assert _run("--results-dir", str(tmp_path), "--check").returncode == 0
    assert "| [a.json](benchmark/a.json) | a | `tools/wakesteer benchmark` |" in (tmp_path / "README.md").read_text()
    (tmp_path / "benchmark" / "b.json").write_text(json.dumps({"what": "b"}))
    proc = _run("--results-dir", str(tmp_path), "--check")
    assert proc.returncode == 1 and "b.json: no 'command' field" in proc.stderr
