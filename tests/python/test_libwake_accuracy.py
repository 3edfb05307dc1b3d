"""libwake against PyWake 2.6.20: every turbine's power, effective wind speed, Ct and TI to round-off
(docs/results/performance.md: "within 5e-12 relative of PyWake"), on the shared fixtures and on random layouts of all four
models. The old requirement was 0.1 % of PyWake; libwake is exact to round-off, so that is what is checked.

Fixtures (tests/data, see each file's `meta`): pywake_row3.json and pywake_row3_niayifar_jimenez.json
were made with PyWake 2.6.20 for the paper's 3-turbine row; pywake_extra.json by
tools/fixtures/gen_pywake_fixtures.py (random layouts, yaw, ws, wd, TI; flow maps; a 10 x 10 farm);
pywake_v80.json (and its table, v80_pywake.csv) by tools/fixtures/gen_pywake_v80_fixtures.py: the
Vestas V80 of Horns Rev 1 on its 80 published positions, the paper's row and random layouts.
"""
import json

import numpy as np
import pytest

from wakesteer.libwake import WakeModel, layout, turbine_table

# pywake_row3.json stores PyWake's figures rounded to about 12 significant digits (e.g. 6075856.76937 W):
# measured worst 4.3e-12 (TI), 3.6e-12 (power), 4.4e-12 (farm total).
ROUNDED_FIXTURE_RTOL = 5e-12
# The other fixtures hold PyWake's doubles in full: measured worst 2.6e-14 (power), 6.3e-15 (wind speed).
FULL_PRECISION_RTOL = 1e-13
POWER_FLOOR_W = 1e3      # turbines at 0 W (below cut-in / beyond cut-out): measured exactly 0 W


def _load(test_data_dir, name):
    return json.loads((test_data_dir / name).read_text())


def _assert_power(power_w, ref_w, rtol, what):
    ref = np.asarray(ref_w, dtype=float)
    err = np.abs(np.asarray(power_w) - ref) / np.maximum(ref, POWER_FLOOR_W)
    assert err.max() <= rtol, f"{what}: worst relative power error {err.max():.3g}"


def _assert_close(value, ref, rtol, what):
    np.testing.assert_allclose(value, ref, rtol=rtol, atol=0.0, err_msg=what)


@pytest.mark.parametrize("config,model", [("A", "bastankhah-jimenez"), ("B", "niayifar-jimenez-crespo")])
def test_row3_configs_a_and_b(test_data_dir, config, model):
    row = _load(test_data_dir, "pywake_row3.json")["row3"]
    res = row["results"][config]
    wm = WakeModel(model)
    wm.set_layout(row["x"], row["y"])
    n_checked = 0
    for a, yaw in enumerate(row["yaw_sets"]):
        for b, wd in enumerate(row["wd"]):
            for c, ws in enumerate(row["ws"]):
                r = wm.evaluate(ws, wd, row["TI"], yaw)
                what = f"config {config} yaw {yaw} wd {wd}"
                _assert_power(r.power_w, res["Power"][a][b][c], ROUNDED_FIXTURE_RTOL, what)
                _assert_close(r.ws_eff_mps, res["WS_eff"][a][b][c], ROUNDED_FIXTURE_RTOL, what)
                _assert_close(r.ct, res["CT"][a][b][c], ROUNDED_FIXTURE_RTOL, what)
                _assert_close(r.ti_eff, res["TI_eff"][a][b][c], ROUNDED_FIXTURE_RTOL, what)
                assert r.power_w.sum() == pytest.approx(res["P_total"][a][b][c], rel=ROUNDED_FIXTURE_RTOL, abs=0)
                n_checked += 1
    assert n_checked == 7 * 9


def test_row3_niayifar_jimenez_mpc_default(test_data_dir):
    cases = _load(test_data_dir, "pywake_row3_niayifar_jimenez.json")["cases"]
    assert {c["ti"] for c in cases} == {0.05, 0.07, 0.10}
    wm = WakeModel("niayifar-jimenez")
    for case in cases:
        wm.set_layout(case["x_m"], case["y_m"])
        r = wm.evaluate(case["ws_mps"], case["wd_deg"], case["ti"], case["yaw_deg"])
        what = f"wd {case['wd_deg']} ti {case['ti']} yaw {case['yaw_deg']}"
        _assert_power(r.power_w, case["power_w"], FULL_PRECISION_RTOL, what)
        _assert_close(r.ws_eff_mps, case["ws_eff_mps"], FULL_PRECISION_RTOL, what)


def test_random_layouts_all_models(test_data_dir):
    data = _load(test_data_dir, "pywake_extra.json")
    models = {}
    seen = set()
    for case in data["cases"]:
        wm = models.setdefault(case["model"], WakeModel(case["model"], max_turbines=64))
        wm.set_layout(case["x_m"], case["y_m"])
        r = wm.evaluate(case["ws_mps"], case["wd_deg"], case["ti"], case["yaw_deg"])
        what = f"{case['model']} {case.get('label', '')}"
        _assert_power(r.power_w, case["power_w"], FULL_PRECISION_RTOL, what)
        _assert_close(r.ws_eff_mps, case["ws_eff_mps"], FULL_PRECISION_RTOL, what)
        _assert_close(r.ct, case["ct"], FULL_PRECISION_RTOL, what)
        _assert_close(r.ti_eff, case["ti_eff"], FULL_PRECISION_RTOL, what)
        seen.add(case["model"])
    assert seen == {"bastankhah-jimenez", "niayifar-jimenez", "niayifar-jimenez-crespo", "bastankhah-hill"}


def test_grid_10x10(test_data_dir):
    g = _load(test_data_dir, "pywake_extra.json")["grid10x10"]
    wm = WakeModel(g["model"], max_turbines=100)
    wm.set_layout(g["x_m"], g["y_m"])
    r = wm.evaluate(g["ws_mps"], g["wd_deg"], g["ti"], g["yaw_deg"])
    _assert_power(r.power_w, g["power_w"], FULL_PRECISION_RTOL, "10x10 grid")
    _assert_close(r.ws_eff_mps, g["ws_eff_mps"], FULL_PRECISION_RTOL, "10x10 grid")
    _assert_close(r.ct, g["ct"], FULL_PRECISION_RTOL, "10x10 grid")
    _assert_close(r.ti_eff, g["ti_eff"], FULL_PRECISION_RTOL, "10x10 grid")


def test_flow_maps(test_data_dir):
    maps = _load(test_data_dir, "pywake_extra.json")["flow_map"]
    assert {m["model"] for m in maps} >= {"bastankhah-jimenez", "bastankhah-hill"}
    for fm in maps:
        wm = WakeModel(fm["model"])
        wm.set_layout(fm["x_m"], fm["y_m"])
        gx, gy = np.meshgrid(fm["grid_x_m"], fm["grid_y_m"])  # [iy][ix]
        field = wm.flow_field(fm["ws_mps"], fm["wd_deg"], fm["ti"], gx, gy, fm["yaw_deg"])
        _assert_close(field, fm["ws_eff_mps"], FULL_PRECISION_RTOL, fm["model"])


def test_yaw_steers_wake_to_minus_y_at_270():
    """docs/design.md's convention check: +20 deg at wd 270 moves the wake to -y (PyWake: y/D = -0.36 at 5 D)."""
    wm = WakeModel("bastankhah-jimenez")
    wm.set_layout([0.0], [0.0])
    d = wm.diameter_m
    ys = np.linspace(-1.5 * d, 1.5 * d, 3001)
    field = wm.flow_field(10.0, 270.0, 0.07, np.full_like(ys, 5 * d), ys, [20.0])
    centre_over_d = ys[np.argmin(field)] / d
    assert -0.40 < centre_over_d < -0.32
    field_neg = wm.flow_field(10.0, 270.0, 0.07, np.full_like(ys, 5 * d), ys, [-20.0])
    assert ys[np.argmin(field_neg)] / d == pytest.approx(-centre_over_d, abs=1e-3)


def _assert_case(wm, case, what):
    wm.set_layout(case["x_m"], case["y_m"])
    r = wm.evaluate(case["ws_mps"], case["wd_deg"], case["ti"], case["yaw_deg"])
    _assert_power(r.power_w, case["power_w"], FULL_PRECISION_RTOL, what)
    _assert_close(r.ws_eff_mps, case["ws_eff_mps"], FULL_PRECISION_RTOL, what)
    _assert_close(r.ct, case["ct"], FULL_PRECISION_RTOL, what)
    _assert_close(r.ti_eff, case["ti_eff"], FULL_PRECISION_RTOL, what)


def test_v80_all_models_match_pywake(test_data_dir):
    """The V80 on Horns Rev 1 (80 turbines), the paper's row and random layouts, every configuration:
    measured worst 6.8e-15 (power), 7.1e-15 (Ct), 9.4e-16 (wind speed)."""
    data = _load(test_data_dir, "pywake_v80.json")
    models, seen, n_hornsrev = {}, set(), 0
    for case in data["cases"]:
        wm = models.setdefault(case["model"], WakeModel(case["model"], max_turbines=80, turbine="v80"))
        _assert_case(wm, case, f"v80 {case['model']} {case['label']}")
        seen.add(case["model"])
        n_hornsrev += len(case["x_m"]) == 80
    assert seen == {"bastankhah-jimenez", "niayifar-jimenez", "niayifar-jimenez-crespo", "bastankhah-hill"}
    assert n_hornsrev == 4 * 6


def test_v80_table_and_hornsrev1_layout_are_pywakes(test_data_dir):
    """libwake's built-in V80 and Horns Rev 1 are PyWake's, value for value; PyWake's linear table
    with its ends held: 33.3 kW and Ct 0.409 at 3.5 m/s, 2 MW and 0.053 at 26 m/s."""
    data = _load(test_data_dir, "pywake_v80.json")
    t = turbine_table("v80")
    ref = data["turbine"]
    assert (t["diameter_m"], t["hub_height_m"]) == (ref["diameter_m"], ref["hub_height_m"]) == (80.0, 70.0)
    for key in ("ws_mps", "power_w", "ct"):
        assert t[key].tolist() == ref[key], key
    x, y = layout("hornsrev1", turbine="v80")
    assert x.tolist() == data["hornsrev1"]["x_m"] and y.tolist() == data["hornsrev1"]["y_m"]
    wm = WakeModel("bastankhah-jimenez", turbine="v80")
    for probe in data["probes"]:
        power_w, ct = wm.turbine_power_ct(probe["ws_mps"], probe["yaw_deg"])
        assert power_w == pytest.approx(probe["power_w"], rel=1e-14, abs=1e-6), probe
        assert ct == pytest.approx(probe["ct"], rel=1e-14, abs=1e-15), probe
    held = {p["ws_mps"]: p for p in data["probes"] if p["yaw_deg"] == 0}
    assert held[3.5]["power_w"] == pytest.approx(33300.0) and held[3.5]["ct"] == pytest.approx(0.409)
    assert held[26.0]["power_w"] == 2e6 and held[26.0]["ct"] == 0.053


def test_v80_from_its_csv_table_is_the_builtin_one(test_data_dir):
    """--turbine PATH:D=80:hub=70 with the table PyWake's V80 has gives the built-in v80's results."""
    case = next(c for c in _load(test_data_dir, "pywake_v80.json")["cases"]
                if c["model"] == "niayifar-jimenez" and len(c["x_m"]) == 80)
    csv = WakeModel("niayifar-jimenez", max_turbines=80, turbine=f"{test_data_dir / 'v80_pywake.csv'}:D=80:hub=70")
    assert csv.diameter_m == 80.0
    _assert_case(csv, case, "v80 from its CSV table")
