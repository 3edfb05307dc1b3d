"""Turbines and layouts by name or specification: libwake's lw_turbine_from_spec / lw_layout_from_spec,
the one place that the processes' --turbine / --layout, bench mpc and wake-eval share (through the
binding here). Every bad input is one error line naming the file and its line."""
import numpy as np
import pytest

from wakesteer.libwake import (MAX_PROCESS_TURBINES, LibwakeError, WakeModel, layout, layout_names, turbine_names,
                               turbine_table, validate_layout)

DTU_D_M = 178.3


def test_names():
    assert turbine_names() == ["dtu10mw", "v80"]
    assert layout_names() == ["row3", "grid4x4", "hornsrev1"]


def test_named_layouts():
    """row3 is the processes' old default exactly; grid4x4 the benches' old 16 turbines; both in the
    turbine's diameters; hornsrev1 the 80 positions, whatever the turbine."""
    x, y = layout("row3")
    assert x.tolist() == [0.0, 891.5, 1783.0] and y.tolist() == [0.0, 0.0, 0.0]
    x, y = layout("grid4x4")
    assert x.tolist() == [(i % 4) * 5 * DTU_D_M for i in range(16)]
    assert y.tolist() == [(i // 4) * 4 * DTU_D_M for i in range(16)]
    x, y = layout("grid4x4", turbine="v80")
    assert sorted(set(x.tolist())) == [0.0, 400.0, 800.0, 1200.0] and sorted(set(y.tolist())) == [0.0, 320.0, 640.0, 960.0]
    x, y = layout("hornsrev1", turbine="v80")
    assert x.size == 80 and x.min() == 0 and y.min() == 0 and x.max() == 5518 and y.max() == 3891
    assert np.array_equal(layout("hornsrev1")[0], x)
    with pytest.raises(LibwakeError, match="more turbines than the maximum of 64"):
        layout("hornsrev1", capacity=64)


def test_layout_from_pairs_and_csv(tmp_path):
    x, y = layout("0,0; 500,10 ;1000,-10;")
    assert x.tolist() == [0, 500, 1000] and y.tolist() == [0, 10, -10]
    f = tmp_path / "farm.csv"
    f.write_text("# my farm\nx_m,y_m\n0,0\n\n600, 0\n# a comment\n1200,300\n")
    x, y = layout(str(f))
    assert x.tolist() == [0, 600, 1200] and y.tolist() == [0, 0, 300]


LAYOUT_FILES = [  # (content, what the error says, its line)
    ("x_m,y_m\n0,0\n1000\n", "1 value, expected 2 (x_m,y_m)", 3),
    ("x_m\n0\n", "is not 'x_m,y_m'", 1),
    ("x_m,y_m\n0,0\n1000,abc\n", "'abc' is not a number (y_m)", 3),
    ("x_m,y_m\n0,0\nnan,0\n", "'nan' is not a finite number (x_m)", 3),
    ("x_m,y_m\n0,0\n# far\n1000,0\n100,0\n", "is 100 m from turbine 0 (line 2)", 5),
    ("x_m,y_m\n0,0\n1000,0\n1000,0\n", "duplicates turbine 1 (line 3)", 4),
    ("x_m,y_m\n" + "".join(f"{1000 * i},0\n" for i in range(129)), "more than the maximum of 128 turbines", 130),
    # the header names each column with its unit, exactly: kilometres are not read as metres
    ("x_km,y_km\n0,0\n1,0\n", "column 1 is 'x_km', expected x_m (m)", 1),
    ("x_m,y_km\n0,0\n1000,0\n", "column 2 is 'y_km', expected y_m (m)", 1),
    ("x,y\n0,0\n1000,0\n", "column 1 is 'x', expected x_m (m)", 1),
    ("y_m,x_m\n0,0\n1000,0\n", "does not name the columns x_m,y_m", 1),
]


@pytest.mark.parametrize("content,says,line", LAYOUT_FILES, ids=[c[1] for c in LAYOUT_FILES])
def test_bad_layout_file_names_file_and_line(tmp_path, content, says, line):
    f = tmp_path / "farm.csv"
    f.write_text(content)
    with pytest.raises(LibwakeError) as e:
        layout(str(f))
    assert f"{f}:{line}: " in str(e.value) and says in str(e.value), str(e.value)


@pytest.mark.parametrize("spec,says", [
    ("0,0;100,0", "closer than one rotor diameter (178.3 m)"), ("0,0;0,0", "duplicates turbine 0"),
    ("0,0;1", "1 value, expected 2"), ("0,inf", "not a finite number"), (";", "no turbine"),
    ("/nonexistent/farm.csv", "cannot read '/nonexistent/farm.csv'"), ("row4", "row3, grid4x4, hornsrev1"),
])
def test_bad_layout_spec(spec, says):
    with pytest.raises(LibwakeError, match="layout") as e:
        layout(spec)
    assert says in str(e.value), str(e.value)


def test_empty_layout_file(tmp_path):
    f = tmp_path / "empty.csv"
    f.write_text("x_m,y_m\n")
    with pytest.raises(LibwakeError, match=f"{f}: no turbine"):
        layout(str(f))


def test_validate_layout():
    validate_layout([0, 178.3], [0, 0], DTU_D_M)  # exactly one diameter apart: allowed
    for x, y, says in [([], [], "no turbine"), ([0, 100], [0, 0], "closer than one rotor diameter"),
                       ([0, 0], [5, 5], "duplicates"), ([0, float("nan")], [0, 0], "not finite"),
                       (list(range(0, 1000 * 129, 1000)), [0] * 129, "129 turbines is more than the maximum of 128")]:
        with pytest.raises(LibwakeError) as e:
            validate_layout(x, y, DTU_D_M, MAX_PROCESS_TURBINES)
        assert says in str(e.value), (x, str(e.value))


def test_turbine_from_csv(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("# a 3 MW machine\nws_mps,power_w,ct\n3,0,0.8\n10,3000000,0.8\n25,3000000,0.1\n")
    t = turbine_table(f"{f}:D=100:hub=80")
    assert (t["diameter_m"], t["hub_height_m"]) == (100.0, 80.0) and t["power_w"].tolist() == [0, 3e6, 3e6]
    assert turbine_table(f"{f}:hub=80:D=100")["diameter_m"] == 100.0  # either order
    wm = WakeModel("niayifar-jimenez", turbine=f"{f}:D=100:hub=80")
    assert wm.turbine_power_ct(6.5)[0] == pytest.approx(1.5e6)
    # PyWake's spelling of the same units (tests/data/dtu10mw_pywake.csv's header) and any case
    f.write_text("ws_m_s,power_W,CT\n3,0,0.8\n10,3000000,0.8\n")
    assert turbine_table(f"{f}:D=100:hub=80")["power_w"].tolist() == [0, 3e6]
    dtu = turbine_table("dtu10mw")
    assert (dtu["diameter_m"], dtu["hub_height_m"], dtu["power_w"][8]) == (178.3, 119.0, 6849310.0)


TURBINE_FILES = [  # (content, what the error says, its line)
    ("ws_mps,power_w,ct\n3,0,0.8\n10,5e6,0.8\n8,5e6,0.8\n", "does not follow 10 m/s (the table must be sorted by ws", 4),
    ("ws_mps,power_w,ct\n3,0,0.8\n10,5e6,0.8\n10,5e6,0.8\n", "does not follow 10 m/s", 4),
    ("ws_mps,power_w,ct\n3,-5,0.8\n10,5e6,0.8\n", "negative power", 2),
    ("ws_mps,power_w,ct\n3,0,0.8\n10,5e6\n", "2 columns, expected 3 (ws_mps,power_w,ct)", 3),
    ("ws_mps,power_w\n3,0\n10,5e6\n", "2 columns, expected 3", 1),
    ("ws_mps,ct,power_w\n3,0.8,0\n10,0.8,5e6\n", "does not name the columns ws_mps,power_w,ct", 1),
    ("ws_mps,power_w,ct\n3,0,0.8\n10,5 MW,0.8\n", "'5 MW' is not a number (column 2", 3),
    ("ws_mps,power_w,ct\n3,0,0.8\n10,nan,0.8\n", "'nan' is not finite", 3),
    # the header names each column with its unit, exactly: kW are not read as W
    ("ws_mps,power_kw,ct\n3,0,0.8\n10,5000,0.8\n", "column 2 is 'power_kw', expected power_w (W)", 1),
    ("ws_kmh,power_w,ct\n3,0,0.8\n10,5e6,0.8\n", "column 1 is 'ws_kmh', expected ws_mps (m/s)", 1),
    ("ws,power,ct\n3,0,0.8\n10,5e6,0.8\n", "column 1 is 'ws', expected ws_mps (m/s)", 1),
    ("ws_mps,power_w,ct_pct\n3,0,80\n10,5e6,80\n", "column 3 is 'ct_pct', expected ct (dimensionless)", 1),
]


@pytest.mark.parametrize("content,says,line", TURBINE_FILES, ids=[c[1] for c in TURBINE_FILES])
def test_bad_turbine_file_names_file_and_line(tmp_path, content, says, line):
    f = tmp_path / "t.csv"
    f.write_text(content)
    with pytest.raises(LibwakeError) as e:
        turbine_table(f"{f}:D=100:hub=80")
    assert f"{f}:{line}: " in str(e.value) and says in str(e.value), str(e.value)


@pytest.mark.parametrize("spec,says", [
    ("iea15mw", "unknown turbine 'iea15mw'"), ("t.csv", "needs its rotor diameter and hub height"),
    ("t.csv:D=100", "needs its rotor diameter and hub height"), ("t.csv:D=-1:hub=80", "'D=-1' is neither"),
    ("t.csv:D=100:hub=80:tilt=5", "'tilt=5' is neither"), ("/nonexistent/t.csv:D=100:hub=80", "cannot read"),
])
def test_bad_turbine_spec(spec, says):
    with pytest.raises(LibwakeError, match="turbine") as e:
        turbine_table(spec)
    assert says in str(e.value), str(e.value)


def test_the_default_farm_count_is_libwakes_row3():
    """closed_loop.farm_turbines answers the default farm without libwake (a controller built
    alone has none, test_trainer_firmware): its constant must be libwake's row3."""
    from wakesteer.libwake import layout
    from wakesteer.envs import closed_loop
    assert closed_loop.farm_turbines() == closed_loop.PAPER_ROW_TURBINES == len(layout("row3")[0])
    assert closed_loop.farm_turbines("row3", "v80") == 3
