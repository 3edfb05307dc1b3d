"""tools/wakesteer mpc-cost: the MPC cost as a tool, against an independent implementation of the
paper's MPC on PyWake (tests/data/mpc_cost_cases.json, made by tools/fixtures/gen_mpc_fixtures.py), against
libwake's steady answer for a hold plan, and with bad lines."""
import json
import subprocess

import numpy as np
import pytest

from wakesteer.libwake import WakeModel


def run_tool(build_dir, lines):
    proc = subprocess.run([str(build_dir / "tools" / "wakesteer-mpc-cost")], input="\n".join(lines) + "\n",
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return [json.loads(line) for line in proc.stdout.splitlines()]


def test_hold_plan_is_the_steady_power_over_the_horizon(build_dir):
    case = {"wd_deg": 268, "ws_mps": 9, "ti": 0.08, "yaw0_deg": [10, 5, 0], "o": [[0.5, 0.5]] * 3}
    out = run_tool(build_dir, [json.dumps(case)])[0]
    wm = WakeModel("niayifar-jimenez")
    wm.set_layout([0, 891.5, 1783], [0, 0, 0])
    steady = wm.evaluate(9, 268, 0.08, [10, 5, 0]).power_w
    assert out["J_joules"] == pytest.approx(steady.sum() * 500.0, rel=1e-12)
    assert np.allclose(out["power_w"], steady[:, None], rtol=1e-12)
    assert np.asarray(out["yaw_deg"]).shape == (3, 100)


def test_bad_lines_get_errors(build_dir):
    good = {"wd_deg": 265, "ws_mps": 10, "ti": 0.07, "yaw0_deg": [0, 0, 0], "o": [[0.5, 0.5]] * 3}
    bad = ["not json", json.dumps({**good, "o": [[0.5, 0.5]]}), json.dumps({**good, "yaw0_deg": [0, 0]}),
           json.dumps({**good, "o": [[1.5, 0.5]] * 3}), json.dumps({**good, "model": "nope"}),
           json.dumps({k: v for k, v in good.items() if k != "ti"}), json.dumps({**good, "dt_s": 0}),
           json.dumps({**good, "ws_mps": -3})]
    out = run_tool(build_dir, [json.dumps(good)] + bad + [json.dumps(good)])
    assert len(out) == len(bad) + 2
    assert all(set(o) == {"error"} for o in out[1:-1])
    assert out[0] == out[-1]


def test_against_independent_pywake_mpc(build_dir, test_data_dir):
    data = json.loads((test_data_dir / "mpc_cost_cases.json").read_text())
    cases = data["cases"]
    keys = ("wd_deg", "ws_mps", "ti", "dt_s", "yaw0_deg", "o", "model", "history_deg", "x_m", "y_m")
    out = run_tool(build_dir, [json.dumps({k: c[k] for k in keys if k in c}) for c in cases])
    worst = 0.0
    for case, got in zip(cases, out):
        assert "error" not in got, (case, got)
        assert got["J_joules"] == pytest.approx(case["J_joules"], rel=1e-8), case
        np.testing.assert_allclose(got["yaw_deg"], case["yaw_deg"], atol=1e-9)
        np.testing.assert_allclose(got["omega"], case["omega"], atol=1e-9)
        ref = np.asarray(case["power_w"])
        err = np.abs(np.asarray(got["power_w"]) - ref) / np.maximum(ref, 1e3)
        worst = max(worst, float(err.max()))
    assert worst < 1e-8


def test_solve_close_to_the_independent_optimum(build_dir, test_data_dir):
    """The MPC's back-to-front DIRECT (40 evaluations a turbine) against scipy's DIRECT with 2000 a
    turbine on the PyWake implementation: within 0.2 % of its J (docs/results/performance.md; measured
    -0.01 ... -0.16 % on the four solves), the hold cost within the cost's 1e-8 (measured 6e-11)."""
    solves = json.loads((test_data_dir / "mpc_cost_cases.json").read_text())["solves"]
    lines = [json.dumps({"wd_deg": s["wd_deg"], "ws_mps": s["ws_mps"], "ti": s["ti"], "dt_s": s["dt_s"],
                         "yaw0_deg": s["yaw0_deg"], "model": s["model"], "solve": True}) for s in solves]
    for ref, got in zip(solves, run_tool(build_dir, lines)):
        assert got["J_hold"] == pytest.approx(ref["J_hold"], rel=1e-8)
        assert got["J_opt"] >= ref["J_opt"] * (1 - 0.002), (ref["model"], ref["wd_deg"])
        assert max(abs(a - b) for a, b in zip(got["final_yaw_deg"], ref["final_yaw_deg"])) < 3.0
