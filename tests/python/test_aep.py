"""Steady AEP (`tools/wakesteer aep --mode steady`): equal to PyWake 2.6.20's aep() on Horns Rev 1 over its
wind rose (tests/data/pywake_aep.json, tools/fixtures/gen_pywake_aep_fixtures.py) for both PyWake presets,
greedy, yawed and without wakes; the command's report on a small farm; the yaw table's interpolation."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO_ROOT
from wakesteer.steady.aep import (YawTableError, aep_gwh, farm_power_over_rose, load_yaw_table, no_wake_power, sector_of,
                           yaw_table_from_dict)
from wakesteer.libwake import WakeModel, layout, turbine_table
from wakesteer.steady.windrose import load_wind_rose

FIXTURE = json.loads((REPO_ROOT / "tests" / "data" / "pywake_aep.json").read_text())
AEP_TOOL = ["-m", "wakesteer.evaluation.aep"]
REL_TOL = 1e-6  # the target; measured: round-off (about 1e-15)


@pytest.fixture(scope="module")
def hornsrev1():
    rose = load_wind_rose("hornsrev1", turbine_ws_mps=turbine_table("v80")["ws_mps"])
    x, y = layout("hornsrev1", turbine="v80")
    assert np.allclose(x.min(), 0) and x.size == 80
    return rose, x, y


def yaw_rule(x, rose):
    """The fixture's YAW_RULE, per bin of the rose."""
    assert FIXTURE["meta"]["yaw_rule"] == "yaw_ilk = 20 sin(2 pi (i / n + wd / 360)) for ws < 12 m/s, else 0"
    n = x.size
    i = np.arange(n)[None, :]
    yaw = 20.0 * np.sin(2 * np.pi * (i / n + rose.wd_deg[:, None] / 360.0))
    return np.where(rose.ws_mps[:, None] < 12.0, yaw, 0.0)


@pytest.mark.parametrize("case", FIXTURE["cases"], ids=lambda c: c["model"])
def test_steady_aep_equals_pywake_on_hornsrev1(hornsrev1, case):
    rose, x, y = hornsrev1
    model = WakeModel(case["model"], max_turbines=80, turbine="v80")
    model.set_layout(x, y)
    greedy = farm_power_over_rose(model, rose)
    ref = case["aep_gwh"]
    assert aep_gwh(rose.freq, greedy) == pytest.approx(ref["greedy"], rel=REL_TOL)
    assert aep_gwh(rose.freq, no_wake_power(model, rose)) == pytest.approx(ref["no_wake"], rel=REL_TOL)
    yawed = farm_power_over_rose(model, rose, yaw_rule(x, rose))
    assert aep_gwh(rose.freq, yawed) == pytest.approx(ref["yaw_rule"], rel=REL_TOL)
    # Split over three libwake contexts in threads: the same powers bit for bit.
    others = [WakeModel(case["model"], max_turbines=80, turbine="v80") for _ in range(2)]
    for m in others:
        m.set_layout(x, y)
    assert np.array_equal(farm_power_over_rose([model, *others], rose), greedy)
    sector = sector_of(rose.wd_deg, 12)
    for s, want in enumerate(case["sector_greedy_gwh"]):
        m = sector == s
        assert aep_gwh(rose.freq[m], greedy[m]) == pytest.approx(want, rel=REL_TOL)


def test_sectors_are_centred_on_north():
    assert list(sector_of(np.array([0.0, 14.9, 15.0, 345.0, 344.9, 359.9, 180.0]), 12)) == [0, 0, 1, 0, 11, 0, 6]


def _aep(*args, timeout=600):
    proc = subprocess.run([sys.executable, *AEP_TOOL, *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def small_rose(tmp_path):
    path = tmp_path / "row.csv"
    path.write_text("# two directions along the row, one across it\nwd_deg,ws_mps,freq,ti\n"
                    "265,8,0.2,0.07\n265,10,0.2,0.07\n270,10,0.2,0.07\n275,10,0.2,0.07\n0,10,0.1,0.07\n")
    return path


def test_the_aep_command_reports_greedy_optimal_no_wake_and_uplift(tmp_path):
    table = tmp_path / "built.json"
    r, table_text = _aep("--layout", "row3", "--wind-rose", str(small_rose(tmp_path)), "--model", "niayifar-jimenez",
                         "--sectors", "4", "--lut-out", str(table))
    g = r["aep_gwh"]
    assert g["no_wake"] > g["steady_optimal"] > g["greedy"] > 0
    assert r["uplift_pct"] == pytest.approx(100 * (g["steady_optimal"] / g["greedy"] - 1))
    assert r["uplift_pct"] > 5.0  # steering along the row's 265/275 gains some 20 % there
    assert r["wind_rose"]["n_bins"] == 5 and r["wind_rose"]["freq_sum"] == pytest.approx(0.9)
    # Four sectors: 0 (the bin across the row: nothing to steer), 270 (the rest).
    by = {s["wd_center_deg"]: s for s in r["sectors"]}
    assert set(by) == {0.0, 270.0} and by[0.0]["uplift_pct"] == pytest.approx(0.0, abs=1e-12)
    for k in ("greedy", "steady_optimal", "no_wake"):
        assert sum(s["aep_gwh"][k] for s in r["sectors"]) == pytest.approx(g[k], rel=1e-12)
    p = r["provenance"]
    assert p["command"].startswith("tools/wakesteer aep ") and p["git_revision"] and p["cpu_model"] and p["date"]
    assert r["lut"]["built_here"] and r["lut"]["sha256"]
    # The same table given back with --lut: the same numbers.
    again, _ = _aep("--layout", "row3", "--wind-rose", str(small_rose(tmp_path)), "--model", "niayifar-jimenez",
                    "--sectors", "4", "--lut", str(table))
    assert again["aep_gwh"] == g and not again["lut"]["built_here"]


def test_the_shipped_row_table_gives_an_uplift_over_the_rose(tmp_path):
    r, _ = _aep("--layout", "row3", "--wind-rose", str(small_rose(tmp_path)),
                "--lut", str(REPO_ROOT / "models" / "lut" / "row3.json"))
    assert r["uplift_pct"] > 5.0 and r["lut"]["model"] == "niayifar-jimenez"


@pytest.mark.parametrize("args,mentions", [
    (["--layout", "grid4x4", "--lut", str(REPO_ROOT / "models" / "lut" / "row3.json")], "is for 3 turbines"),
    (["--layout", "nowhere"], "--layout"),
    (["--turbine", "v90"], "--turbine"),
    (["--model", "jensen"], "--model 'jensen'"),
])
def test_a_bad_farm_or_table_is_one_line(tmp_path, args, mentions):
    proc = subprocess.run([sys.executable, *AEP_TOOL, "--wind-rose", str(small_rose(tmp_path)), *args],
                          capture_output=True, text=True, timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and proc.stdout == "" and len(lines) == 1, proc.stderr
    assert lines[0].startswith("aep: ") and mentions in lines[0], lines


def test_the_help_names_every_flag():
    proc = subprocess.run([sys.executable, *AEP_TOOL, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for flag in ("--mode", "--layout", "--turbine", "--wind-rose", "--model", "--ti", "--lut", "--lut-out",
                 "--no-optimal", "--bound", "--min-gain", "--above-rated", "--sectors", "--workers", "--progress", "--json",
                 "--controllers", "--speeds", "--seeds", "--burn-in", "--duration", "--out", "--stop-after", "--no-progress",
                 "--engine", "--ray-address", "--ray-cpus", "--sectors-per-task", "--ray-retries"):
        assert flag in proc.stdout, flag


def _table(wd, ws, yaw):
    return yaw_table_from_dict({"format": "wakesteer-yaw-table", "version": 1, "layout": {"x_m": [0.0], "y_m": [0.0]},
                                "wd_deg": wd, "ws_mps": ws, "yaw_deg": yaw}, "t")


def test_the_table_is_interpolated_as_the_controller_interpolates_it():
    # Periodic over 0/90/180/270: across north between 270 and 360 = 0.
    t = _table([0.0, 90.0, 180.0, 270.0], [8.0, 12.0],
               [[[0.0], [9.0], [18.0], [27.0]], [[10.0], [19.0], [28.0], [37.0]]])
    assert t.periodic
    got = t.lookup(np.array([45.0, 315.0, 360.0, -45.0, 45.0, 45.0, 45.0]), np.array([8, 8, 8, 8, 10, 4, 20.0]))
    assert got[:, 0] == pytest.approx([4.5, 13.5, 0.0, 13.5, 9.5, 4.5, 14.5])
    # A sector: greedy outside it, its end values at its ends.
    s = _table([260.0, 270.0, 280.0], [10.0], [[[5.0], [0.0], [-5.0]]])
    assert not s.periodic
    assert list(s.lookup(np.array([259.9, 260.0, 265.0, 280.0, 280.1]), np.full(5, 10.0))[:, 0]) == [0, 5, 2.5, -5, 0]


def test_a_table_for_another_farm_is_refused(tmp_path):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"format": "wakesteer-yaw-table", "version": 1, "layout": {"x_m": [0, 900], "y_m": [0, 0]},
                                "wd_deg": [270.0], "ws_mps": [10.0], "yaw_deg": [[[0.0, 0.0]]]}))
    with pytest.raises(YawTableError, match="turbine 1 is not where"):
        load_yaw_table(str(path), [0.0, 891.5], [0.0, 0.0])


def test_bench_aep_says_when_pywake_is_absent(tmp_path):
    out = tmp_path / "bench.json"
    env = {k: v for k, v in __import__("os").environ.items() if k != "WAKESTEER_PYWAKE_PYTHON"}
    proc = subprocess.run([sys.executable, "-m", "wakesteer.bench.aep", "--models",
                           "bastankhah-jimenez", "--repeats", "1", "--json", str(out)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "PyWake absent" in proc.stderr and "no ratio" in proc.stderr
    r = json.loads(out.read_text())
    assert "absent" in r["pywake"] and "ratio_median" not in r["models"]["bastankhah-jimenez"]
    lw = r["models"]["bastankhah-jimenez"]["libwake"]
    assert lw["aep_gwh"] == pytest.approx(FIXTURE["cases"][0]["aep_gwh"]["greedy"], rel=REL_TOL) and lw["min_s"] > 0
    assert r["provenance"]["command"].startswith("tools/wakesteer bench aep") and r["provenance"]["cpu_model"]
