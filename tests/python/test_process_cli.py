"""wakesteer-sim and wakesteer-controller given wrong flag values: each says so in exactly one line
on stderr, naming the process and the flag, prints nothing on stdout, and exits non-zero before it
touches LCM (a timeout here would mean it started serving instead)."""
import json
import subprocess

import pytest

SIM_CASES = [
    (["--dt", "abc"], "--dt"), (["--dt", "0"], "--dt"), (["--dt", "nan"], "--dt"), (["--dt", "1e400"], "--dt"),
    (["--dt"], "--dt"), (["--envs", "0"], "--envs"), (["--envs", "1.5"], "--envs"), (["--envs", "300"], "--envs"),
    (["--seed", "-1"], "--seed"), (["--seed", "2.5"], "--seed"), (["--run-id", "1e20"], "--run-id"),
    (["--run-id", "0.5"], "--run-id"), (["--mode", "fast"], "--mode"), (["--pace", "-1"], "--pace"),
    (["--layout", "0,0;1"], "--layout"), (["--layout", "/nonexistent.csv"], "--layout"),
    (["--hold-yaw", "1,2"], "--hold-yaw"), (["--hold-yaw", "100,0,0"], "--hold-yaw"),
    (["--hold-yaw", "a,b,c"], "--hold-yaw"), (["--ws", "-1"], "--ws"), (["--ti", "2"], "--ti"),
    (["--wd-noise", "abc"], "--wd-noise"), (["--bogus"], "--bogus"),
    (["--standalone", "--scenario", "bogus"], "bogus"), (["--standalone", "--scenario", "csv:/nonexistent"], "/nonexistent"),
    (["--standalone", "--yaw-step", "garbage"], "--yaw-step"), (["--standalone", "--yaw-step", "10:7:5"], "--yaw-step"),
    (["--standalone", "--yaw-step", "10:0:95"], "--yaw-step"),
    (["--failure", "trip:5:100"], "--failure"), (["--failure", "bogus:0:100"], "bogus"),
    (["--failure", "trip:0:-5"], "--failure"), (["--failure", "trip:0"], "--failure"),
    (["--failure", "anemometer-noisy:1:100:0:-3"], "--failure"), (["--failure", "yaw-slow:0:100:0:1.5"], "--failure"),
    (["--failure", "trip:x:100"], "--failure"), (["--failure"], "--failure"),
    (["--lockstep-timeout", "0"], "--lockstep-timeout"), (["--lockstep-timeout", "nan"], "--lockstep-timeout"),
    (["--env-ids", "3-1"], "--env-ids"), (["--env-ids", "0-256"], "--env-ids"), (["--env-ids", "1.5-3"], "--env-ids"),
    (["--env-ids", "7"], "--env-ids"), (["--env-ids", "-1-3"], "--env-ids"), (["--env-ids"], "--env-ids"),
    (["--envs", "2", "--env-ids", "0-2"], "--env-ids"),
    (["--truth", "sometimes"], "--truth"), (["--truth"], "--truth"),
]

CONTROLLER_CASES = [
    (["--mode", "bogus"], "--mode"), (["--mode"], "--mode"), (["--yaw", "abc"], "--yaw"), (["--mode", "fixed"], "--yaw"),
    (["--mode", "fixed", "--yaw", "10,10"], "--yaw"), (["--mode", "fixed", "--yaw", "50,0,0"], "--yaw"),
    (["--envs", "0"], "--envs"), (["--envs", "300"], "--envs"), (["--envs", "2.5"], "--envs"),
    (["--run-id", "abc"], "--run-id"), (["--run-id", "1.5"], "--run-id"), (["--dt", "0.1"], "--dt"),
    (["--period", "0"], "--period"), (["--rl-period", "0"], "--rl-period"), (["--yaw-limit", "91"], "--yaw-limit"),
    (["--yaw-limit", "nan"], "--yaw-limit"), (["--model", "nope"], "--model"), (["--layout", "x"], "--layout"),
    (["--input-timeout", "-1"], "--input-timeout"), (["--solve-budget-ms", "0"], "--solve-budget-ms"),
    (["--start-after", "-5"], "--start-after"), (["--bogus"], "--bogus"),
    (["--meas-timeout", "-1"], "--meas-timeout"), (["--meas-timeout", "abc"], "--meas-timeout"),
    (["--mode", "mpc-policy", "--policy", "/nonexistent"], "/nonexistent"), (["--mode", "rl-policy"], "--policy"),
    (["--status", "never"], "--status"), (["--status"], "--status"),
    (["--mode", "lut", "--lut", "/nonexistent"], "/nonexistent"), (["--lut"], "--lut"),
]


def _one_clear_error(binary, name, args, mentions):
    proc = subprocess.run([str(binary), *args], capture_output=True, text=True, timeout=60)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode != 0, (args, proc.stderr)
    assert proc.stdout == "", (args, proc.stdout)
    assert len(lines) == 1, (args, proc.stderr)
    assert lines[0].startswith(f"{name}: ") and mentions in lines[0], (args, lines[0])
    assert lines[0].count("see --help") <= 1, lines[0]


@pytest.mark.parametrize("args,mentions", SIM_CASES, ids=[" ".join(a) for a, _ in SIM_CASES])
def test_simulator_wrong_flag_values(build_dir, args, mentions):
    _one_clear_error(build_dir / "simulator" / "process" / "wakesteer-sim", "wakesteer-sim", args, mentions)


@pytest.mark.parametrize("args,mentions", CONTROLLER_CASES, ids=[" ".join(a) for a, _ in CONTROLLER_CASES])
def test_controller_wrong_flag_values(build_dir, args, mentions):
    _one_clear_error(build_dir / "controller" / "process" / "wakesteer-controller", "wakesteer-controller", args,
                     mentions)


# Bad farms: {dir} is a scratch folder holding FILES; each error names the flag, and for a
# file the file and its line, before the process touches LCM. Both processes parse them alike.
FILES = {
    "short.csv": "x_m,y_m\n0,0\n1000\n",
    "word.csv": "x_m,y_m\n0,0\n1000,far\n",
    "close.csv": "x_m,y_m\n0,0\n# the second\n150,0\n",
    "dup.csv": "x_m,y_m\n0,0\n900,0\n900,0\n",
    "empty.csv": "x_m,y_m\n",
    "many.csv": "x_m,y_m\n" + "".join(f"{1000 * i},0\n" for i in range(129)),
    "unsorted.csv": "ws_mps,power_w,ct\n3,0,0.8\n10,5e6,0.8\n9,5e6,0.8\n",
    "negative.csv": "ws_mps,power_w,ct\n3,0,0.8\n10,-5e6,0.8\n",
    "column.csv": "ws_mps,power_w,ct\n3,0,0.8\n10,5e6\n",
    "km.csv": "x_km,y_km\n0,0\n1,0\n",
    "kw.csv": "ws_mps,power_kw,ct\n3,0,0.8\n10,5000,0.8\n",
}
FARM_CASES = [
    (["--layout", "0,0;100,0"], "closer than one rotor diameter (178.3 m)"),
    (["--layout", "grid4x4", "--turbine", "v80", "--layout", "0,0;60,0"], "is 60 m from turbine 0 at (0, 0), closer than one rotor diameter (80 m)"),
    (["--layout", "0,0;0,0"], "duplicates turbine 0"), (["--layout", "0,nan"], "--layout"),
    (["--layout", ";"], "no turbine"), (["--layout", "{dir}/empty.csv"], "{dir}/empty.csv: no turbine"),
    (["--layout", "{dir}/short.csv"], "{dir}/short.csv:3: 1 value"), (["--layout", "{dir}/word.csv"], "{dir}/word.csv:3:"),
    (["--layout", "{dir}/close.csv"], "{dir}/close.csv:4:"), (["--layout", "{dir}/dup.csv"], "{dir}/dup.csv:4:"),
    (["--layout", "{dir}/many.csv"], "{dir}/many.csv:130: more than the maximum of 128"),
    (["--layout", "row5"], "row3, grid4x4, hornsrev1"), (["--turbine", "v90"], "unknown turbine 'v90'"),
    (["--turbine"], "--turbine"), (["--turbine", "{dir}/unsorted.csv"], "needs its rotor diameter and hub height"),
    (["--turbine", "{dir}/unsorted.csv:D=80:hub=70"], "{dir}/unsorted.csv:4: ws 9 m/s does not follow 10 m/s"),
    (["--turbine", "{dir}/negative.csv:D=80:hub=70"], "{dir}/negative.csv:3: negative power"),
    (["--turbine", "{dir}/column.csv:D=80:hub=70"], "{dir}/column.csv:3: 2 columns"),
    (["--turbine", "{dir}/none.csv:D=80:hub=70"], "{dir}/none.csv: cannot read"),
    (["--layout", "{dir}/km.csv"], "{dir}/km.csv:1: the header 'x_km,y_km': column 1 is 'x_km', expected x_m (m)"),
    (["--turbine", "{dir}/kw.csv:D=80:hub=70"], "{dir}/kw.csv:1: the header 'ws_mps,power_kw,ct': column 2 is 'power_kw', expected power_w (W)"),
]


@pytest.fixture(scope="module")
def farm_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("farms")
    for name, text in FILES.items():
        (d / name).write_text(text)
    return d


@pytest.mark.parametrize("process", ["simulator", "controller"])
@pytest.mark.parametrize("args,mentions", FARM_CASES, ids=[" ".join(a) for a, _ in FARM_CASES])
def test_bad_farm_is_one_clear_error(build_dir, farm_files, process, args, mentions):
    binary = {"simulator": build_dir / "simulator" / "process" / "wakesteer-sim",
              "controller": build_dir / "controller" / "process" / "wakesteer-controller"}[process]
    flag = "--turbine" if "--turbine" in args[-2:] or args == ["--turbine"] else "--layout"
    fill = [a.replace("{dir}", str(farm_files)) for a in args]
    _one_clear_error(binary, binary.name, fill, mentions.replace("{dir}", str(farm_files)))
    _one_clear_error(binary, binary.name, fill, flag + ":" if len(args) > 1 else flag)


def _standalone_powers(build_dir, *farm):
    proc = subprocess.run([str(build_dir / "simulator" / "process" / "wakesteer-sim"), "--standalone", *farm,
                           "--no-turbulence", "--burn-in", "50", "--duration", "50"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])["mean_turbine_power_w"]


def test_simulator_farm_flags_take_effect(build_dir, test_data_dir):
    """--turbine and --layout change the farm simulated: the V80 row (5 D of 80 m) makes the V80's
    1.341 MW at 10 m/s in front, its CSV table the same farm to the digit, hornsrev1 80 turbines;
    without the flags, the DTU 10 MW row of before."""
    v80 = _standalone_powers(build_dir, "--layout", "row3", "--turbine", "v80")
    assert len(v80) == 3 and v80[0] == pytest.approx(1341000.0) and v80[1] < 0.5 * v80[0]
    assert _standalone_powers(build_dir, "--turbine", f"{test_data_dir / 'v80_pywake.csv'}:D=80:hub=70") == v80
    assert _standalone_powers(build_dir) == _standalone_powers(build_dir, "--layout", "0,0;891.5,0;1783,0")
    assert _standalone_powers(build_dir)[0] == pytest.approx(6849310.0)
    assert len(_standalone_powers(build_dir, "--layout", "hornsrev1", "--turbine", "v80")) == 80
