"""Failure injection against the plausibility checks, end to end: the simulator's
--failure / CMD_FAILURE breaks one turbine's sensor or actuator in the closed loop (simulator and
controller as LCM processes, the shipped SAC-MPC policy); the controller must flag that turbine,
and no other, within the bound of its kind, react (turbine_fault; no farm-wide greedy for an
embedded policy), never command beyond the 33 deg limit, and raise no alarm without a failure.
The detection times and power figures are those of `tools/wakesteer failures` (docs/safety.md)."""
import json
import os

import pytest

pytest.importorskip("lcm")

# kind -> (the fault it must raise, the bound on its detection time [s] after the onset)
EXPECTED = {
    "anemometer-stuck": ("ws_stuck", 30.0),
    "anemometer-noisy": ("ws_implausible", 90.0),
    "anemometer-garbage": ("ws_implausible", 30.0),
    "vane-bias": ("wd_bias", 200.0),
    "yaw-stuck": ("yaw_actuator", 30.0),
    "yaw-slow": ("yaw_actuator", 30.0),
    "trip": ("tripped", 15.0),
    "silent": ("silent", 20.0),
}


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


@pytest.fixture(scope="module")
def report(build_dir, tmp_path_factory):
    _need_namespace()
    from wakesteer.reliability import failures
    path = tmp_path_factory.mktemp("failures") / "report.json"
    assert failures.main(["--controller", "mpc-policy", "--wd", "265", "--duration", "700", "--json", str(path)]) == 0
    return json.loads(path.read_text())


def test_the_table_covers_every_failure_kind(report):
    from wakesteer.envs import closed_loop
    assert sorted(r["failure"]["kind"] for r in report["failures"]) == sorted(closed_loop.FAILURE_KINDS)


def test_no_alarm_without_a_failure(report):
    assert report["no_failure_flagged"] == [{}]


@pytest.mark.parametrize("kind", sorted(EXPECTED))
def test_each_failure_is_flagged_on_its_turbine_only(report, kind):
    row = next(r for r in report["failures"] if r["failure"]["kind"] == kind)
    fault, bound_s = EXPECTED[kind]
    turbine, onset_s = row["failure"]["turbine"], row["failure"]["t_start_s"]
    for case in row["cases"]:
        assert f"{turbine}:{fault}" in case["flagged"], case
        assert all(k.startswith(f"{turbine}:") for k in case["flagged"]), case  # nobody else
        assert 0.0 <= case["flagged"][f"{turbine}:{fault}"] - onset_s <= bound_s, case
        assert "turbine_fault" in case["fallbacks"], case
        assert "greedy" not in case["fallbacks"], case  # the embedded policy keeps steering the rest
        assert case["yaw_deg_max_abs"] <= 33.0 + 1e-9, case


def test_a_biased_vane_costs_the_checked_farm_nothing(report):
    # The policy reads the healthy vanes' median instead of T1's +10 deg. The shipped correction
    # policy's estimate comes from the free-stream vane (T0 here), so trusting T1's costs it little
    # too (docs/safety.md: +0.00 % both ways; the policy shipped before it lost 0.98 point unchecked): the
    # checked farm is held to a bound, and cleaning must never cost more than trusting.
    row = next(r for r in report["failures"] if r["failure"]["kind"] == "vane-bias")
    assert row["power_vs_no_failure_pct"] >= -0.25, row
    assert row["power_vs_no_failure_pct"] >= row["power_vs_no_failure_unchecked_pct"] - 0.1, row


def test_a_garbage_anemometer_costs_the_checked_farm_nothing(report):
    # Its wind speed comes from the power curve instead. How much trusting the garbage would cost
    # depends on how much the shipped policy leans on that turbine's anemometer (the 100 k policy:
    # about a point; the 500 k one hardly at all), so only the checked farm is held to a bound.
    row = next(r for r in report["failures"] if r["failure"]["kind"] == "anemometer-garbage")
    assert row["power_vs_no_failure_pct"] >= -0.25, row


def test_a_failure_is_also_taken_on_the_command_line(build_dir, tmp_path):
    # Standalone: a trip of turbine 0 at 400 s stops its power; turbine 1 then gets the free wind.
    import subprocess
    sim = build_dir / "simulator" / "process" / "wakesteer-sim"
    out = tmp_path / "trace.csv"
    proc = subprocess.run([str(sim), "--standalone", "--burn-in", "0", "--duration", "900", "--failure", "trip:0:400",
                           "--trace", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "failure trip on turbine 0 from t = 400 s to the end" in proc.stderr
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in lines[1:]]
    p0 = [float(r["power_w_0"]) for r in rows if float(r["t_s"]) > 420]
    p1_before = [float(r["power_w_1"]) for r in rows if 200 < float(r["t_s"]) < 400]
    p1_after = [float(r["power_w_1"]) for r in rows if float(r["t_s"]) > 700]
    assert max(p0) == 0.0
    assert sum(p1_after) / len(p1_after) > 1.3 * sum(p1_before) / len(p1_before)
