"""The measured-inflow and table controller modes closed loop on the paper's case (wd 265, short): mpc-measured (the MPC
fed the controller's own estimate from the turbines' measurements, its errors against the truth
reported) and lut (the shipped yaw table on the filtered measured wd); both gain over greedy. And
a yaw table the controller cannot use is refused in one line before the loop starts."""
import json
import os
import subprocess
import sys

import pytest

from conftest import REPO_ROOT

COMMON = ["--wd", "265", "--burn-in", "300", "--duration", "400", "--seed", "3"]


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _eval(build_dir, port, *args):
    env = dict(os.environ, LCM_DEFAULT_URL=f"udpm://239.255.76.67:{port}?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", *args],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def greedy(build_dir):
    _need_namespace()
    return _eval(build_dir, 7941, "--controller", "greedy", *COMMON)["cases"][0]


def test_mpc_measured_gains_and_reports_its_estimate_errors(build_dir, greedy):
    res = _eval(build_dir, 7942, "--controller", "mpc-measured", *COMMON)
    case = res["cases"][0]
    gain = case["mean_farm_power_w"] / greedy["mean_farm_power_w"] - 1
    assert gain > 0.10, gain  # the idealised MPC gains about +20 % here
    assert 5.0 < case["yaw_deg_max_abs"] <= 33.0 + 1e-9
    err = res["estimate_abs_error"]
    assert err == case["estimate_abs_error"]
    # Of the free-stream turbine's vane and anemometer over a minute (the truth: 265 deg, 10 m/s, 0.07).
    assert 0.0 < err["wd_deg"] < 2.0, err
    assert 0.0 < err["ws_mps"] < 1.0, err
    assert 0.0 <= err["ti"] < 0.05, err
    assert "inflow_stale" not in case["fallbacks"], case["fallbacks"]


def test_lut_gains_with_the_shipped_table(build_dir, greedy):
    table = json.loads((REPO_ROOT / "models" / "lut" / "row3.json").read_text())
    assert table["format"] == "wakesteer-yaw-table" and table["model"] == "niayifar-jimenez"
    case = _eval(build_dir, 7943, "--controller", "lut", *COMMON)["cases"][0]
    gain = case["mean_farm_power_w"] / greedy["mean_farm_power_w"] - 1
    assert gain > 0.05, gain
    assert 5.0 < case["yaw_deg_max_abs"] <= 33.0 + 1e-9
    assert "estimate_abs_error" not in case


@pytest.mark.parametrize("text,mentions", [
    ("{not json", "not a JSON object"),
    ('{"format": "wakesteer-yaw-table", "version": 1}', "'layout' is missing"),
    ('{"format":"wakesteer-yaw-table","version":1,"layout":{"x_m":[0,500],"y_m":[0,0]},"wd_deg":[0],"ws_mps":[10],'
     '"yaw_deg":[[[0,0]]]}', "2 turbines"),
])
def test_a_bad_table_is_one_clear_error(build_dir, tmp_path, text, mentions):
    path = tmp_path / "table.json"
    path.write_text(text)
    binary = build_dir / "controller" / "process" / "wakesteer-controller"
    proc = subprocess.run([str(binary), "--mode", "lut", "--lut", str(path)], capture_output=True, text=True, timeout=60)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and proc.stdout == "", proc.stderr
    assert len(lines) == 1 and lines[0].startswith("wakesteer-controller: --lut: ") and mentions in lines[0], lines


def test_lut_build_writes_a_table_the_controller_runs(build_dir, tmp_path, greedy):
    out = tmp_path / "sector.json"
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.lut", "build",
                           "--wd", "255:286:5", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout.strip().splitlines()[-1])
    table = json.loads(out.read_text())
    assert table["format"] == "wakesteer-yaw-table" and table["version"] == 1 and table["wd_deg"][0] == 255.0
    assert table["command"].startswith("tools/wakesteer lut build") and table["git_revision"]
    rows = dict(zip(table["wd_deg"], table["yaw_deg"][0]))
    # The row is symmetric about 270: mirrored set points at 265 and 275, the last turbine greedy.
    assert rows[265.0][0] < -10 and rows[265.0] == [-v if v else 0.0 for v in rows[275.0]] and rows[265.0][2] == 0.0
    gain = printed["gain"]["steady_model_vs_greedy"]["10"]
    assert gain["at_wd_pct"]["265"] > 20.0 and gain == table["gain"]["steady_model_vs_greedy"]["10"]
    case = _eval(build_dir, 7944, "--controller", "lut", "--lut", str(out), *COMMON)["cases"][0]
    assert case["mean_farm_power_w"] > 1.05 * greedy["mean_farm_power_w"]


def test_lut_build_refuses_bad_axes(tmp_path):
    for args in (["--wd", "0:400:1"], ["--wd", "270,260"], ["--ws", "-1"], ["--bound", "0"]):
        proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.lut", "build", *args,
                               "--out", str(tmp_path / "t.json")], capture_output=True, text=True, timeout=60)
        assert proc.returncode != 0 and "lut build:" in proc.stderr and not (tmp_path / "t.json").exists(), (args, proc.stderr)


def test_eval_takes_a_list_of_wind_directions(build_dir):
    _need_namespace()
    res = _eval(build_dir, 7945, "--controller", "greedy", "--wd", "265,270", "--wd", "275", "--burn-in", "0",
                "--duration", "60")
    assert [c["wd_deg"] for c in res["cases"]] == [265.0, 270.0, 275.0]
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", "--controller",
                           "greedy", "--wd", "265,x"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--wd" in proc.stderr and "265,x" in proc.stderr


RAMP = ["--wd", "270", "--burn-in", "300", "--duration", "600", "--seed", "503",
        "--scenario", "wd-ramp:260:280:300:900"]  # 2 deg a minute, on a validation field


def test_the_adaptive_estimate_follows_a_ramp_the_smooth_one_lags(build_dir):
    # The same ramp for three estimators: the smooth (EMA 0.3) lags it by several degrees, the
    # adaptive one's line follows it (mean error well under the fast mean's lag).
    _need_namespace()
    smooth = _eval(build_dir, 7944, "--controller", "mpc-measured", *RAMP)["estimate_abs_error"]["wd_deg"]
    # read at the present (no lead) to compare with the truth of the solve's moment
    adaptive = _eval(build_dir, 7945, "--controller", "mpc-adaptive", "--estimate-wd-lead", "0", *RAMP)
    case = adaptive["cases"][0]
    err = adaptive["estimate_abs_error"]
    assert smooth > 2.5, smooth
    assert err["wd_deg"] < 1.5 and err["wd_deg"] < smooth / 2, (err, smooth)
    assert err["ws_mps"] < 1.0 and err["ti"] < 0.05, err
    assert "inflow_stale" not in case["fallbacks"], case["fallbacks"]
    lut = _eval(build_dir, 7946, "--controller", "lut-adaptive", *RAMP)["cases"][0]
    assert 5.0 < lut["yaw_deg_max_abs"] <= 33.0 + 1e-9 and "inflow_stale" not in lut["fallbacks"]
