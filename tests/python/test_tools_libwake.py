"""The libwake tools as a user runs them: wake-eval (JSON lines), the steady yaw optimum of the
paper's case against PyWake's (tests/data/pywake_steady_yaw.json: -14.58/-17.47 deg, +24.05 % at wd 265;
-16.05/-23.78 deg, +11.39 % at 270), and the benchmark's JSON."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest


WAKE_EVAL = [sys.executable, "-m", "wakesteer.evaluation.wake_eval"]


def _env():
    return dict(os.environ)


def _wake_eval(lines):
    proc = subprocess.run(WAKE_EVAL, input="\n".join(lines) + "\n", capture_output=True, text=True,
                          env=_env(), timeout=60)
    assert proc.returncode == 0, proc.stderr
    return [json.loads(line) for line in proc.stdout.splitlines()]


def test_wake_eval_matches_library_and_survives_bad_lines(build_dir):
    good = {"x_m": [0, 891.5, 1783], "y_m": [0, 0, 0], "ws_mps": 10, "wd_deg": 270, "ti": 0.07,
            "yaw_deg": [20, 15, 0], "model": "bastankhah-jimenez"}
    bad = [
        "this is not json",
        json.dumps({**good, "y_m": [0, 0]}),                    # unequal lengths
        json.dumps({k: v for k, v in good.items() if k != "wd_deg"}),  # missing field
        json.dumps(good).replace("10,", "NaN,", 1),              # NaN
        json.dumps({**good, "model": "no-such-model"}),          # unknown model
        json.dumps({**good, "x_m": list(range(2000)), "y_m": [0] * 2000, "yaw_deg": [0] * 2000}),
        json.dumps({**good, "ws_mps": "ten"}),
        json.dumps({**good, "ti": -0.2}),
        "[1, 2, 3]",
    ]
    out = _wake_eval([json.dumps(good)] + bad + [json.dumps(good)])
    assert len(out) == 2 + len(bad)
    for reply in out[1:-1]:
        assert set(reply) == {"error"} and reply["error"], reply
    assert out[0] == out[-1]
    from wakesteer.libwake import WakeModel
    wm = WakeModel("bastankhah-jimenez")
    wm.set_layout(good["x_m"], good["y_m"])
    r = wm.evaluate(10, 270, 0.07, good["yaw_deg"])
    np.testing.assert_allclose(out[0]["power_w"], r.power_w, rtol=0, atol=1e-6)
    np.testing.assert_allclose(out[0]["ws_eff_mps"], r.ws_eff_mps, rtol=0, atol=1e-12)
    assert set(out[0]) == {"power_w", "ws_eff_mps", "ct", "ti_eff"}


def test_wake_eval_refuses_unknown_keys_by_name(build_dir):
    """A key the tool does not know is an error line naming it, not silently dropped, and so is a
    turbine it does not know (never the DTU 10 MW's answer for another turbine); the next line is served."""
    good = {"x_m": [0, 891.5], "y_m": [0, 0], "ws_mps": 10, "wd_deg": 270, "ti": 0.07}
    out = _wake_eval([json.dumps({**good, "turbine": "iea-15mw"}),
                      json.dumps({**good, "yaw": [20, 0], "TI": 0.1}),
                      json.dumps(good)])
    assert len(out) == 3
    assert set(out[0]) == {"error"} and "unknown turbine 'iea-15mw'" in out[0]["error"], out[0]
    assert set(out[1]) == {"error"} and "'yaw'" in out[1]["error"] and "'TI'" in out[1]["error"], out[1]
    assert set(out[2]) == {"power_w", "ws_eff_mps", "ct", "ti_eff"} and len(out[2]["power_w"]) == 2


def test_wake_eval_turbines(build_dir, test_data_dir, tmp_path):
    """"turbine": "v80" (PyWake's answer, from tests/data/pywake_v80.json), the same table as a CSV
    path with D and hub, the DTU 10 MW by default; bad farms and turbine files are error lines naming
    what is wrong (the file and its line), and the tool goes on."""
    case = next(c for c in json.loads((test_data_dir / "pywake_v80.json").read_text())["cases"]
                if c["model"] == "niayifar-jimenez" and len(c["x_m"]) == 80)
    line = {k: case[k] for k in ("x_m", "y_m", "ws_mps", "wd_deg", "ti", "yaw_deg", "model")}
    csv = f"{test_data_dir / 'v80_pywake.csv'}:D=80:hub=70"
    bad_table = tmp_path / "t.csv"
    bad_table.write_text("ws_mps,power_w,ct\n3,0,0.8\n10,5e6,0.8\n9,5e6,0.8\n")
    two = {"x_m": [0, 891.5], "y_m": [0, 0], "ws_mps": 10, "wd_deg": 270, "ti": 0.07}
    out = _wake_eval([json.dumps({**line, "turbine": "v80"}), json.dumps({**line, "turbine": csv}),
                      json.dumps({**two, "x_m": [0, 100]}), json.dumps({**two, "x_m": [0, 0]}),
                      json.dumps({**two, "turbine": f"{bad_table}:D=80:hub=70"}),
                      json.dumps({**two, "turbine": str(bad_table)}), json.dumps({**two, "turbine": 80}),
                      json.dumps({**two, "turbine": "v80", "x_m": [0, 60]}),
                      json.dumps(two), json.dumps({**two, "turbine": "dtu10mw"})])
    assert len(out) == 10
    ref = np.asarray(case["power_w"])
    assert np.max(np.abs(np.asarray(out[0]["power_w"]) - ref) / np.maximum(ref, 1e3)) < 1e-13
    assert out[1] == out[0]
    assert "closer than one rotor diameter (178.3 m)" in out[2]["error"], out[2]
    assert "duplicates turbine 0" in out[3]["error"], out[3]
    assert f"{bad_table}:4: ws 9 m/s does not follow 10 m/s" in out[4]["error"], out[4]
    assert "needs its rotor diameter and hub height" in out[5]["error"], out[5]
    assert "'turbine' must be" in out[6]["error"], out[6]
    assert "closer than one rotor diameter (80 m)" in out[7]["error"], out[7]
    assert out[8] == out[9] and out[8]["power_w"][0] == pytest.approx(6849310.0)


# docs/results/performance.md: the optimum's farm power within 1e-9 relative of PyWake's, its yaws within 0.001 deg.
STEADY_OPTIMUM_POWER_RTOL = 1e-9
STEADY_OPTIMUM_YAW_DEG = 0.001


def test_steady_yaw_optimum_matches_pywake(build_dir, test_data_dir):
    """wakesteer-steady-yaw (NLopt DIRECT, then BOBYQA, on libwake) finds PyWake 2.6.20's optimum of the
    paper's row: tests/data/pywake_steady_yaw.json, an independent search on PyWake itself (a 0.5 deg grid,
    then Nelder-Mead; tools/fixtures/gen_pywake_steady_yaw.py), wd 265/270/275, the tool's default model
    and the MPC's. At wd 270 the row is mirror-symmetric and either optimum is PyWake's."""
    ref = json.loads((test_data_dir / "pywake_steady_yaw.json").read_text())
    assert ref["meta"]["py_wake_version"] == "2.6.20"
    exe = build_dir / "tools" / "wakesteer-steady-yaw"
    worst_power, worst_yaw = 0.0, 0.0
    for model in sorted({c["model"] for c in ref["cases"]}):
        cases = [c for c in ref["cases"] if c["model"] == model]
        proc = subprocess.run([str(exe), "--model", model, "--wd", ",".join(f"{c['wd_deg']:g}" for c in cases),
                               "--json"], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        rows = {r["wd_deg"]: r for r in map(json.loads, proc.stdout.splitlines())}
        for c in cases:
            r = rows[c["wd_deg"]]
            assert (r["ws_mps"], r["ti"]) == (c["ws_mps"], c["ti"]) and c["bound_deg"] == 33.0
            yaw, ref_yaw = np.array(r["yaw_deg"], dtype=float), np.array(c["yaw_deg"], dtype=float)
            if c["wd_deg"] == 270.0 and yaw[0] * ref_yaw[0] < 0:
                yaw = -yaw  # the mirror optimum
            assert r["greedy_w"] == pytest.approx(c["greedy_w"], rel=STEADY_OPTIMUM_POWER_RTOL)
            worst_power = max(worst_power, abs(r["optimal_w"] / c["optimal_w"] - 1))
            worst_yaw = max(worst_yaw, float(np.max(np.abs(yaw - ref_yaw))))
            assert abs(r["gain_pct"] - c["gain_pct"]) <= 1e-4 + 100 * 2 * STEADY_OPTIMUM_POWER_RTOL  # printed to 1e-4
            assert all(abs(y) <= 33.0 for y in r["yaw_deg"])
    print(f"steady optimum against PyWake: worst power {worst_power:.1e} relative, worst yaw {worst_yaw:.1e} deg")
    assert worst_power <= STEADY_OPTIMUM_POWER_RTOL
    assert worst_yaw <= STEADY_OPTIMUM_YAW_DEG


def test_steady_yaw_rejects_bad_flags(build_dir):
    exe = build_dir / "tools" / "wakesteer-steady-yaw"
    for args in (["--wd", "abc"], ["--model", "nope"], ["--bound", "-3"], ["--frobnicate"]):
        proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=30)
        assert proc.returncode == 2, args
        assert proc.stderr.strip().count("\n") == 0 and "wakesteer-steady-yaw:" in proc.stderr


def test_bench_prints_json(build_dir):
    proc = subprocess.run([str(build_dir / "tools" / "wakesteer-bench-wake"), "--repeats", "1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    row = json.loads(proc.stdout)
    for key in ("eval_3wt_us", "batch1000_3wt_ms", "grid10x10_ms", "machine"):
        assert key in row
    assert row["eval_3wt_us"] > 0 and row["grid10x10_ms"] > 0
