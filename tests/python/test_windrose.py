"""Wind roses (`--wind-rose`): the shipped Horns Rev 1 rose, and a bad rose refused with its file and line."""
import math
import subprocess
import sys

import numpy as np
import pytest

from wakesteer.libwake import turbine_table
from wakesteer.steady.windrose import WindRoseError, load_wind_rose, parse_wind_rose, rose_names

V80_WS = turbine_table("v80")["ws_mps"]


def test_the_named_hornsrev1_rose_is_pywakes_site():
    assert "hornsrev1" in rose_names()
    rose = load_wind_rose("hornsrev1", turbine_ws_mps=V80_WS)
    assert rose.n_bins == 360 * 23
    assert np.array_equal(rose.wd_axis(), np.arange(360.0)) and np.array_equal(rose.ws_axis(), np.arange(3.0, 26.0))
    assert np.all(rose.ti == 0.1) and np.all(rose.freq > 0)
    # The probability of 2.5-25.5 m/s at Horns Rev 1: most of the year, not all of it.
    assert 0.95 < rose.freq.sum() < 1.0


def test_a_rose_without_ti_takes_the_default_and_columns_in_any_order():
    rose = parse_wind_rose("# a comment\nfreq,ws_mps,wd_deg\n0.25,8,270\n0.5,10,270\n\n# more\n0.25,8,0\n", "r.csv",
                           default_ti=0.06)
    assert list(rose.wd_deg) == [270, 270, 0] and list(rose.ws_mps) == [8, 10, 8] and np.all(rose.ti == 0.06)
    assert math.isclose(rose.freq.sum(), 1.0)


HEADER = "wd_deg,ws_mps,freq,ti\n"


@pytest.mark.parametrize("body,line,mentions", [
    ("270,8,-0.1,0.1\n", 2, "freq -0.1"),
    ("270,8,nan,0.1\n", 2, "freq nan"),
    ("270,8,0.6,0.1\n0,8,0.5,0.1\n", 3, "above 1"),
    ("270,8,0.1,0.1\n0,8,0.1,0.1\n270,8.0,0.1,0.1\n", 4, "already on line 2"),
    ("270,2,0.1,0.1\n", 2, "outside the turbine's table"),
    ("270,26,0.1,0.1\n", 2, "outside the turbine's table"),
    ("270,8,x,0.1\n", 2, "freq 'x' is not a number"),
    ("270,8,0.1\n", 2, "3 values"),
    ("360,8,0.1,0.1\n", 2, "wd_deg 360"),
    ("270,8,0.1,1.5\n", 2, "ti 1.5"),
])
def test_a_bad_bin_is_an_error_naming_its_line(body, line, mentions):
    with pytest.raises(WindRoseError) as e:
        parse_wind_rose(HEADER + body, "site.csv", turbine_ws_mps=V80_WS)
    assert str(e.value).startswith(f"site.csv:{line}: ") and mentions in str(e.value), str(e.value)


@pytest.mark.parametrize("text,mentions", [
    ("# only a comment\n", "no header"),
    ("wd_deg,ws_mps\n270,8\n", "missing column 'freq'"),
    ("wd_deg,freq,ti\n270,0.1,0.1\n", "missing column 'ws_mps'"),
    ("wd_deg,ws_mps,freq,speed\n270,8,0.1,3\n", "unknown column 'speed'"),
    ("270,8,0.1\n", "no header"),
    (HEADER, "no bin"),
])
def test_a_bad_header_or_empty_rose_is_an_error(text, mentions):
    with pytest.raises(WindRoseError) as e:
        parse_wind_rose(text, "site.csv")
    assert str(e.value).startswith("site.csv") and mentions in str(e.value), str(e.value)


def test_a_sum_within_round_off_of_one_is_accepted():
    parse_wind_rose(HEADER + "270,8,0.5,0.1\n0,8,0.5000000005,0.1\n", "r.csv")


def test_the_aep_command_refuses_a_bad_rose_in_one_line(tmp_path):
    rose = tmp_path / "site.csv"
    rose.write_text("# my site\n" + HEADER + "270,8,0.2,0.1\n270,9,-0.2,0.1\n")
    for spec, mentions in ((str(rose), f"{rose}:4: freq -0.2"), (str(tmp_path / "none.csv"), "cannot be read")):
        proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.aep", "--wind-rose", spec,
                               "--no-optimal"], capture_output=True, text=True, timeout=120)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2 and proc.stdout == "", proc.stderr
        assert len(lines) == 1 and lines[0].startswith("aep: --wind-rose: ") and mentions in lines[0], lines
