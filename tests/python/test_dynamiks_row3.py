"""wakesteer-sim against DYNAMIKS 0.0.7 on the paper's row (3 x DTU 10 MW at 5 D), docs/simulator.md's
"Against DYNAMIKS 0.0.7 with WindGym's settings" table and the bounds it states.

tests/data/dynamiks_row3.json holds DYNAMIKS 0.0.7's mean turbine powers with WindGym's settings (Mann
turbulence, dt 5 s; made by tools/fixtures/gen_dynamiks_row3.py in a scratch venv, its `meta` says how) at
wd 270, 10 m/s, TI 0.07, 300 s burn-in then 1000 s, seeds 1 and 2 averaged: greedy and yaw 20/15/0 deg
held from t = 0. The bounds are docs/simulator.md's: greedy farm power within 3 %, the 20/15/0 gain within
5 points (the grid's targets, docs/results/farms.md), every turbine within 11 % (measured -2.86 %, -4.37 points,
worst turbine -10.7 %: the yawed third; ours falls short downstream in turbulence, as on the grid).
tests/data/dynamiks_row3_steady.json is the same row made steady on both sides (no fluctuations, no
meandering, TI still in the eddy viscosity), a diagnostic of the wake model alone: farm within 0.5 %, every
turbine within 0.02 MW, the gain within 1 point (measured +0.25 / -0.08 %, 0.014 MW, -0.45 point).
Both tables' figures in docs/simulator.md are checked against the fixture and our output to their rounding.
"""
import json
import re
import subprocess

import numpy as np
import pytest

from conftest import REPO_ROOT
from wakesteer.libwake import layout

GREEDY_FARM_BOUND = 0.03     # relative
GAIN_BOUND_POINTS = 5.0
TURBINE_BOUND = 0.11         # relative, each turbine, both cases
STEADY_FARM_BOUND = 0.005    # relative
STEADY_TURBINE_BOUND_W = 0.02e6
STEADY_GAIN_BOUND_POINTS = 1.0


def _sim(build_dir, meta, yaw, seed, *extra):
    proc = subprocess.run(
        [str(build_dir / "simulator" / "process" / "wakesteer-sim"), "--standalone", "--layout", "row3",
         "--wd", str(meta["wd_deg"]), "--ws", str(meta["ws_mps"]), "--ti", str(meta["ti"]), "--dt", str(meta["dt_s"]),
         "--hold-yaw", ",".join(f"{v:g}" for v in yaw), "--burn-in", str(meta["burn_in_s"]),
         "--duration", str(meta["duration_s"]), "--seed", str(seed), *extra],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return np.array(json.loads(proc.stdout.splitlines()[-1])["mean_turbine_power_w"])


def _check_meta(meta):
    x, y = layout("row3")
    assert np.allclose(meta["x_m"], x, atol=1e-6) and np.allclose(meta["y_m"], y, atol=1e-6)
    assert meta["dynamiks_version"] == "0.0.7"
    assert (meta["ws_mps"], meta["wd_deg"], meta["ti"], meta["dt_s"]) == (10.0, 270.0, 0.07, 5.0)
    assert meta["cases"] == {"greedy": [0.0, 0.0, 0.0], "fixed": [20.0, 15.0, 0.0]}


def _documented_rows():
    """docs/simulator.md's table: {row label: ([T1, T2, T3, farm] MW, gain % or None)}."""
    rows = {}
    for line in (REPO_ROOT / "docs" / "simulator.md").read_text().splitlines():
        m = re.match(r"\| ((?:greedy|yaw 20/15/0), (?:DYNAMIKS|wakesteer-sim)) \|(.*)\|\s*$", line)
        if m:
            cells = [c.strip() for c in m.group(2).split("|")]
            mw = [float(c.split()[0]) for c in cells[:4]]
            gain = float(cells[4].replace("%", "").replace("+", "")) if cells[4] else None
            rows[m.group(1)] = (mw, gain)
    assert len(rows) == 4, f"docs/simulator.md: the DYNAMIKS table's four rows, found {sorted(rows)}"
    return rows


@pytest.fixture(scope="module")
def reference(test_data_dir):
    return json.loads((test_data_dir / "dynamiks_row3.json").read_text())


def test_against_dynamiks(build_dir, reference):
    meta, dyn = reference["meta"], reference["summary"]
    _check_meta(meta)
    assert (meta["burn_in_s"], meta["duration_s"], meta["seeds"]) == (300.0, 1000.0, [1, 2])
    ours = {case: np.mean([_sim(build_dir, meta, yaw, seed) for seed in meta["seeds"]], axis=0)
            for case, yaw in meta["cases"].items()}
    ref = {case: np.array(dyn[case]["mean_turbine_power_w"]) for case in ours}
    d_gain = 100 * (ref["fixed"].sum() / ref["greedy"].sum() - 1)
    gain = 100 * (ours["fixed"].sum() / ours["greedy"].sum() - 1)
    rel = {case: ours[case] / ref[case] - 1 for case in ours}
    print(f"greedy {np.round(ours['greedy'] * 1e-6, 4)} MW (DYNAMIKS {np.round(ref['greedy'] * 1e-6, 4)}), "
          f"20/15/0 {np.round(ours['fixed'] * 1e-6, 4)} MW ({np.round(ref['fixed'] * 1e-6, 4)}); farm greedy "
          f"{100 * (ours['greedy'].sum() / ref['greedy'].sum() - 1):+.2f} %, turbines "
          f"{np.round(100 * rel['greedy'], 1)} / {np.round(100 * rel['fixed'], 1)} %; gain {gain:+.2f} % "
          f"({d_gain:+.2f} %)")
    assert d_gain == pytest.approx(dyn["fixed_gain_pct"], abs=1e-3)
    assert abs(ours["greedy"].sum() / ref["greedy"].sum() - 1) <= GREEDY_FARM_BOUND
    assert abs(gain - d_gain) <= GAIN_BOUND_POINTS
    for case in ours:
        assert np.all(np.abs(rel[case]) <= TURBINE_BOUND), (case, rel[case])
    # docs/simulator.md's table, to its rounding (0.005 MW, 0.05 points).
    rows = _documented_rows()
    for label, case in (("greedy", "greedy"), ("yaw 20/15/0", "fixed")):
        for who, p in (("DYNAMIKS", ref[case]), ("wakesteer-sim", ours[case])):
            mw, row_gain = rows[f"{label}, {who}"]
            assert np.all(np.abs(np.append(p, p.sum()) * 1e-6 - mw) <= 0.005 + 1e-9), (label, who, mw, p)
    assert abs(rows["yaw 20/15/0, DYNAMIKS"][1] - d_gain) <= 0.05 + 1e-9
    assert abs(rows["yaw 20/15/0, wakesteer-sim"][1] - gain) <= 0.05 + 1e-9


def test_against_steady_dynamiks(build_dir, test_data_dir):
    steady = json.loads((test_data_dir / "dynamiks_row3_steady.json").read_text())
    meta, dyn = steady["meta"], steady["summary"]
    _check_meta(meta)
    ours = {case: _sim(build_dir, meta, yaw, 1, "--no-turbulence") for case, yaw in meta["cases"].items()}
    for case, p in ours.items():
        ref = np.array(dyn[case]["mean_turbine_power_w"])
        print(f"steady {case}: {np.round(p * 1e-6, 4)} MW (DYNAMIKS {np.round(ref * 1e-6, 4)}), farm "
              f"{100 * (p.sum() / ref.sum() - 1):+.2f} %")
        assert abs(p.sum() / ref.sum() - 1) <= STEADY_FARM_BOUND
        assert np.all(np.abs(p - ref) <= STEADY_TURBINE_BOUND_W)
    gain = 100 * (ours["fixed"].sum() / ours["greedy"].sum() - 1)
    assert abs(gain - dyn["fixed_gain_pct"]) <= STEADY_GAIN_BOUND_POINTS
