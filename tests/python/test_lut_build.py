"""`lut build` for any farm: a named layout, a CSV, any turbine, a wd sector across north, a wind rose's
axes; a shipped table is not overwritten without --force; the controller reads what it writes."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO_ROOT
from wakesteer.libwake import layout

LUT = ["-m", "wakesteer.evaluation.lut"]


def _build(*args, timeout=600):
    proc = subprocess.run([sys.executable, *LUT, "build", *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _controller_accepts(build_dir, table, *farm):
    """The controller's lut mode reads the table and finds it fits its farm: it gets past the table
    to LCM, which an unknown provider stops (exit 1) — a refused table is exit 2 before that."""
    binary = build_dir / "controller" / "process" / "wakesteer-controller"
    env = dict(os.environ, LCM_DEFAULT_URL="nosuchprovider://")
    proc = subprocess.run([str(binary), "--mode", "lut", "--lut", str(table), *farm], capture_output=True, text=True,
                          timeout=60, env=env)
    return proc.returncode, proc.stderr


def test_a_grid_table_over_two_speeds_that_the_controller_reads(build_dir, tmp_path):
    out = tmp_path / "grid.json"
    printed = _build("--layout", "grid4x4", "--wd", "265:276:5", "--ws", "8,10", "--out", str(out))
    t = json.loads(out.read_text())
    x, y = layout("grid4x4")
    assert t["layout"] == {"x_m": list(x), "y_m": list(y)} and t["turbine"] == "dtu10mw"
    assert t["wd_deg"] == [265.0, 270.0, 275.0] and t["ws_mps"] == [8.0, 10.0]
    yaw = np.array(t["yaw_deg"])
    assert yaw.shape == (2, 3, 16)
    assert np.all(yaw[:, :, 3::4] == 0.0)  # the last column has nothing downstream: greedy
    assert np.abs(yaw[:, 0, 0]).max() > 10.0
    assert printed["gain"]["steady_model_vs_greedy"]["8"]["at_wd_pct"]["265"] > 10.0
    assert t["optimiser"]["bins"] == 6 and t["optimiser"]["wall_s"] > 0 and t["created"] and t["git_revision"]
    rc, err = _controller_accepts(build_dir, out, "--layout", "grid4x4")
    assert rc == 1 and "LCM init failed" in err, err
    rc, err = _controller_accepts(build_dir, out)  # the row of 3: another farm
    assert rc == 2 and "--lut: the yaw table is for 16 turbines" in err, err


def test_a_sector_across_north_with_a_csv_layout_and_the_v80(build_dir, tmp_path):
    farm = tmp_path / "pair.csv"
    farm.write_text("# two V80 400 m apart north-south\nx_m,y_m\n0,0\n0,400\n")
    out = tmp_path / "north.json"
    _build("--layout", str(farm), "--turbine", "v80", "--wd", "350:370:5", "--out", str(out))
    t = json.loads(out.read_text())
    # 350, 355, 0, 5 and greedy guards at 345 and 10: the controller, reading one ascending axis, is
    # greedy outside the sector.
    assert t["wd_deg"] == [0.0, 5.0, 10.0, 345.0, 350.0, 355.0] and t["optimiser"]["greedy_guard_wd_deg"] == [10.0, 345.0]
    rows = dict(zip(t["wd_deg"], t["yaw_deg"][0]))
    assert rows[10.0] == [0.0, 0.0] and rows[345.0] == [0.0, 0.0]
    # Wind from the north (0 deg): turbine 1 (y 400) is upstream and steers; 0 is waked and greedy.
    assert abs(rows[0.0][1]) > 5.0 and rows[0.0][0] == 0.0 and t["turbine"] == "v80"
    rc, err = _controller_accepts(build_dir, out, "--layout", str(farm), "--turbine", "v80")
    assert rc == 1 and "LCM init failed" in err, err


def test_the_axes_of_a_wind_rose(tmp_path):
    rose = tmp_path / "rose.csv"
    rose.write_text("wd_deg,ws_mps,freq\n0,8,0.25\n90,8,0.25\n180,12,0.25\n270,12,0.25\n")
    out = tmp_path / "rose.json"
    _build("--wind-rose", str(rose), "--out", str(out))
    t = json.loads(out.read_text())
    assert t["wd_deg"] == [0.0, 90.0, 180.0, 270.0] and t["ws_mps"] == [8.0, 12.0]
    proc = subprocess.run([sys.executable, *LUT, "build", "--wind-rose", str(tmp_path / "none.csv"), "--out",
                           str(tmp_path / "x.json")], capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "lut build: --wind-rose:" in proc.stderr and not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("args,mentions", [
    (["--layout", "0,0;10,0"], "--layout"),
    (["--turbine", "nope"], "--turbine"),
    (["--wd", "350:10:0"], "--wd"),
    (["--wd", "0:361:1"], "--wd"),
])
def test_a_bad_farm_or_axis_is_refused(tmp_path, args, mentions):
    proc = subprocess.run([sys.executable, *LUT, "build", *args, "--out", str(tmp_path / "t.json")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and f"lut build: {mentions}" in proc.stderr and not (tmp_path / "t.json").exists(), \
        (args, proc.stderr)


def test_a_shipped_table_is_not_overwritten_without_force():
    shipped = REPO_ROOT / "models" / "lut" / "row3.json"
    before = shipped.read_bytes()
    proc = subprocess.run([sys.executable, *LUT, "build", "--wd", "270", "--out", str(shipped)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "shipped model" in proc.stderr and "--force" in proc.stderr
    assert shipped.read_bytes() == before


def test_the_controller_reads_a_full_rose_table_of_hornsrev1(build_dir, tmp_path):
    """The largest table the project makes: Horns Rev 1's 80 turbines over the rose's 360 directions and
    23 speeds (the reader's bounds: 36001 a axis, 1024 turbines; the farm's 128)."""
    x, y = layout("hornsrev1", turbine="v80")
    wd, ws = list(np.arange(360.0)), list(np.arange(3.0, 26.0))
    yaw = np.round(np.random.default_rng(1).uniform(-25, 25, (len(ws), len(wd), x.size)), 2)
    path = tmp_path / "hr1.json"
    path.write_text(json.dumps({"format": "wakesteer-yaw-table", "version": 1,
                                "layout": {"x_m": list(x), "y_m": list(y)}, "turbine": "v80",
                                "model": "niayifar-jimenez", "wd_deg": wd, "ws_mps": ws, "yaw_deg": yaw.tolist()}))
    rc, err = _controller_accepts(build_dir, path, "--layout", "hornsrev1", "--turbine", "v80")
    assert rc == 1 and "LCM init failed" in err, err
