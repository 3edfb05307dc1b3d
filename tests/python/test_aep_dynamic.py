"""`aep --mode dynamic`: the closed-loop AEP campaign over a sampling of a rose's bins and turbulence fields:
a campaign stopped part-way and started again gives the result of one that ran through; a folder of another
campaign is refused."""
import json
import os
import subprocess
import sys

import pytest


AEP_TOOL = ["-m", "wakesteer.evaluation.aep"]
SMALL = ["--mode", "dynamic", "--sectors", "2", "--speeds", "10", "--seeds", "4,5", "--controllers", "greedy",
         "--burn-in", "0", "--duration", "60", "--no-progress"]


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _run(*args):
    return subprocess.run([sys.executable, *AEP_TOOL, *args], capture_output=True, text=True, timeout=600)


def test_a_stopped_campaign_resumes_to_the_same_result(tmp_path):
    _need_namespace()
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert _run(*SMALL, "--out", str(whole)).returncode == 0
    stopped = _run(*SMALL, "--out", str(parts), "--stop-after", "1")
    assert stopped.returncode == 2 and "run again to resume" in stopped.stderr
    resumed = _run(*SMALL, "--out", str(parts))
    assert resumed.returncode == 0, resumed.stderr
    a, b = (json.loads((d / "result.json").read_text()) for d in (whole, parts))
    assert a["controllers"] == b["controllers"] and b["runs"] == 2
    aep = a["controllers"]["greedy"]["aep_gwh"]
    assert aep["n"] == 2 and aep["ci95"] > 0 and len(a["controllers"]["greedy"]["sector_uplift_pct"]) == 2
    assert a["controllers"]["greedy"]["aep_gwh_per_seed"][0] != a["controllers"]["greedy"]["aep_gwh_per_seed"][1]
    assert a["sampling"]["wd_deg"] == [0.0, 180.0] and 0.9 < a["sampling"]["probability_covered"] <= 1.0
    assert (whole / "uplift_polar.png").stat().st_size > 1000
    assert a["provenance"]["command"].startswith("tools/wakesteer aep --mode dynamic") and a["provenance"]["cpu_model"]
    other = _run(*SMALL[:-1], "--out", str(parts), "--seeds", "4")
    assert other.returncode == 2 and "belongs to another campaign" in other.stderr


def test_bad_dynamic_arguments_are_one_line(tmp_path):
    for args, mentions in ((["--controllers", "greedy,jensen"], "unknown"),
                           (["--controllers", "mpc-policy", "--layout", "grid4x4"], "trained on the paper's row"),
                           (["--controllers", "lut", "--layout", "grid4x4"], "needs --lut FILE"),
                           (["--speeds", "x"], "--speeds")):
        proc = _run("--mode", "dynamic", *args, "--out", str(tmp_path / "c"))
        assert proc.returncode == 2 and mentions in proc.stderr, (args, proc.stderr)
