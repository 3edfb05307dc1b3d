"""wakesteer-sim against DYNAMIKS 0.0.7 on the 4 x 4 grid of DTU 10 MW.

tests/data/dynamiks_grid4x4.json holds DYNAMIKS 0.0.7's mean turbine powers with WindGym's settings
(Mann turbulence, dt 5 s; made by tools/fixtures/gen_dynamiks_grid4x4.py in a scratch venv, its `meta`
says how) at wd 270, 10 m/s, TI 0.07, 300 s burn-in then 1000 s, seeds 1 and 2: greedy and yaw
20/15/10/0 deg by column held from t = 0. This test runs wakesteer-sim on the same cases and seeds (as
test_dynamiks_row3.py compares the row of 3, docs/simulator.md "Against DYNAMIKS 0.0.7 with WindGym's settings") and checks
the issue's targets: greedy farm power within 3 %, the fixed-yaw gain within 5 points. Both are met, with
little to spare (measured -2.77 % and -4.14 points; docs/results/farms.md). It pins our figures to docs/results/farms.md's
table to its rounding (same seed, bit-identical output).

tests/data/dynamiks_grid4x4_steady.json is the same farm made steady (no fluctuations, no meandering, TI
still in the eddy viscosity), a diagnostic: there the two agree to 0.3 % on the farm, so what differs in
turbulence (our downstream columns 4-14 % lower) comes from the turbulent part, not the wake model.
"""
import json
import subprocess

import numpy as np
import pytest

from wakesteer.libwake import layout

N_COL = 4


def _sim(build_dir, meta, yaw, seed, *extra):
    proc = subprocess.run(
        [str(build_dir / "simulator" / "process" / "wakesteer-sim"), "--standalone", "--layout", "grid4x4",
         "--wd", str(meta["wd_deg"]), "--ws", str(meta["ws_mps"]), "--ti", str(meta["ti"]), "--dt", str(meta["dt_s"]),
         "--hold-yaw", ",".join(f"{v:g}" for v in yaw), "--burn-in", str(meta["burn_in_s"]),
         "--duration", str(meta["duration_s"]), "--seed", str(seed), *extra],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return np.array(json.loads(proc.stdout.splitlines()[-1])["mean_turbine_power_w"])


def _columns(p):
    return np.asarray(p).reshape(-1, N_COL).mean(axis=0)


def _mw(v):
    return np.round(np.asarray(v) * 1e-6, 4)


def _check_meta(meta):
    x, y = layout("grid4x4")
    assert np.allclose(meta["x_m"], x, atol=1e-6) and np.allclose(meta["y_m"], y, atol=1e-6)  # same order
    assert meta["dynamiks_version"] == "0.0.7"
    assert (meta["ws_mps"], meta["wd_deg"], meta["ti"], meta["dt_s"]) == (10.0, 270.0, 0.07, 5.0)
    assert meta["cases"]["greedy"] == [0.0] * 16
    assert meta["cases"]["fixed"] == [[20.0, 15.0, 10.0, 0.0][i % N_COL] for i in range(16)]


@pytest.fixture(scope="module")
def reference(test_data_dir):
    return json.loads((test_data_dir / "dynamiks_grid4x4.json").read_text())


def test_same_farm_cases_and_sign(reference):
    """The reference ran on wakesteer's grid4x4 with the issue's settings, and + yaw turns the wake the
    same way in both: to -y at wd 270. DYNAMIKS's upstream column (20 deg) has its mean wake centre at
    -0.20 D 2 D behind the rotor and -0.39 D at 4 D; wakesteer-sim's steady path is -0.188 / -0.364 D
    there (tests/simulator/test_farm.cpp checks -0.188 D at 2 D against DYNAMIKS's steady -0.188)."""
    meta = reference["meta"]
    _check_meta(meta)
    assert (meta["burn_in_s"], meta["duration_s"], meta["seeds"]) == (300.0, 1000.0, [1, 2])
    for run in reference["runs"]:
        centre = np.array(run["wake_centre_y_over_D_at_2D_4D"], dtype=float)
        if run["case"] == "fixed":
            assert np.all(centre[0::N_COL, 0] < -0.15) and np.all(centre[0::N_COL, 1] < -0.3)
        else:
            assert np.all(np.abs(centre[0::N_COL]) < 0.06)


def test_against_dynamiks(build_dir, reference):
    meta, dyn = reference["meta"], reference["summary"]
    ours = {case: np.mean([_sim(build_dir, meta, yaw, seed) for seed in meta["seeds"]], axis=0)
            for case, yaw in meta["cases"].items()}
    d_greedy = np.array(dyn["greedy"]["mean_turbine_power_w"])
    d_fixed = np.array(dyn["fixed"]["mean_turbine_power_w"])
    d_gain = 100 * (d_fixed.sum() / d_greedy.sum() - 1)
    gain = 100 * (ours["fixed"].sum() / ours["greedy"].sum() - 1)
    print(f"greedy farm {ours['greedy'].sum() * 1e-6:.4f} MW (DYNAMIKS {d_greedy.sum() * 1e-6:.4f}), columns "
          f"{_mw(_columns(ours['greedy']))} ({_mw(_columns(d_greedy))}); fixed farm {ours['fixed'].sum() * 1e-6:.4f} "
          f"MW ({d_fixed.sum() * 1e-6:.4f}), columns {_mw(_columns(ours['fixed']))} ({_mw(_columns(d_fixed))}); "
          f"gain {gain:+.3f} % ({d_gain:+.3f} %)")
    assert d_gain == pytest.approx(dyn["fixed_gain_pct"], abs=1e-3)
    # The targets (measured -2.77 % and -4.14 points).
    assert abs(ours["greedy"].sum() / d_greedy.sum() - 1) <= 0.03
    assert abs(gain - d_gain) <= 5.0
    # docs/results/farms.md's table, to its rounding.
    doc_greedy, doc_fixed = [6.967, 1.506, 0.688, 0.558], [5.788, 3.334, 2.408, 1.579]
    assert np.all(np.abs(_columns(ours["greedy"]) * 1e-6 - doc_greedy) <= 0.0005)
    assert np.all(np.abs(_columns(ours["fixed"]) * 1e-6 - doc_fixed) <= 0.0005)
    assert abs(ours["greedy"].sum() * 1e-6 - 38.87) <= 0.005 and abs(ours["fixed"].sum() * 1e-6 - 52.44) <= 0.005
    assert abs(gain - 34.9) <= 0.05


def test_against_steady_dynamiks(build_dir, test_data_dir):
    """No turbulence on either side: the wake model, superposition, yawed Ct and Hill deflection alone.
    Measured: farm +0.25 % greedy, -0.18 % fixed; worst column 0.016 MW; gain +46.6 % against +47.2 %."""
    steady = json.loads((test_data_dir / "dynamiks_grid4x4_steady.json").read_text())
    meta, dyn = steady["meta"], steady["summary"]
    _check_meta(meta)
    for case, yaw in meta["cases"].items():
        ours = _sim(build_dir, meta, yaw, 1, "--no-turbulence")
        ref = np.array(dyn[case]["mean_turbine_power_w"])
        print(f"steady {case}: columns {_mw(_columns(ours))} (DYNAMIKS {_mw(_columns(ref))}), farm "
              f"{ours.sum() * 1e-6:.4f} MW ({ref.sum() * 1e-6:.4f})")
        assert abs(ours.sum() / ref.sum() - 1) <= 0.005
        assert np.all(np.abs(_columns(ours) - _columns(ref)) <= 0.025e6)
        assert np.all(np.abs(ours - ref) <= 0.04e6)  # DYNAMIKS's rows differ by up to 0.03 MW, ours not
        dyn[case]["ours"] = ours
    gain = 100 * (dyn["fixed"]["ours"].sum() / dyn["greedy"]["ours"].sum() - 1)
    assert abs(gain - dyn["fixed_gain_pct"]) <= 1.0
