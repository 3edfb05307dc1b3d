"""Turbulence fields as a protocol resource: the id alone makes the field, the seed the rest; the
split into test / validation / training ids is enforced where trainings and selections are set up;
the paired statistics the benchmark publishes say ahead / behind only past their interval."""
import json
import subprocess

import pytest

from wakesteer.rl import farm
from wakesteer.envs import fields
from wakesteer.rl.config import ConfigError
from wakesteer.evaluation.paired import paired, summary, t_975, verdict


def _standalone(build_dir, *args):
    exe = build_dir / "simulator" / "process" / "wakesteer-sim"
    r = subprocess.run([str(exe), "--standalone", "--burn-in", "50", "--duration", "100", *args],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_the_field_alone_makes_the_turbulence(build_dir):
    own = _standalone(build_dir, "--seed", "5")
    assert own["field"] == 5  # by default the seed's own field
    same = _standalone(build_dir, "--seed", "5", "--field", "5")
    assert same["mean_turbine_power_w"] == own["mean_turbine_power_w"]  # bit for bit
    other_field = _standalone(build_dir, "--seed", "5", "--field", "6")
    other_seed = _standalone(build_dir, "--seed", "6", "--field", "5")
    assert other_field["mean_turbine_power_w"] != own["mean_turbine_power_w"]
    assert other_seed["mean_turbine_power_w"] != own["mean_turbine_power_w"]  # the entry point and noise move
    # seeds that once shared a pooled field (5 % 4 == 1) no longer do
    assert _standalone(build_dir, "--seed", "1")["mean_turbine_power_w"] != own["mean_turbine_power_w"]


def test_a_bad_field_is_refused_with_its_reason(build_dir):
    exe = build_dir / "simulator" / "process" / "wakesteer-sim"
    r = subprocess.run([str(exe), "--standalone", "--field", "-3"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--field" in r.stderr


def test_field_ids_parse_and_roles():
    assert fields.parse("1000-1003,2000,1001") == [1000, 1001, 1002, 1003, 2000]
    assert fields.parse(7) == [7] and fields.parse([3, 3, 4]) == [3, 4]
    for bad in ("", "x", "5-2", "-1", str(2**31), "0-2000000"):
        with pytest.raises(ValueError, match="field ids"):
            fields.parse(bad)
    assert [fields.role(f) for f in (0, 499, 500, 999, 1000, 2**31 - 1)] == \
        ["test", "test", "validation", "validation", "training", "training"]
    assert fields.test_fields(3) == [1, 2, 3]


def test_training_on_reserved_fields_is_refused():
    with pytest.raises(ValueError, match="field 500 is a validation field"):
        fields.check_training([1000, 500])
    with pytest.raises(ValueError, match="field 7 is a test field"):
        fields.check_selection([501, 7], "--select-seeds")
    fields.check_selection([501, 1200])  # validation or training ids select
    with pytest.raises(ConfigError, match="farm.training_fields: field 3 is a test field"):
        farm.load_config(None, ["farm.training_fields=1000-1002,3"])
    with pytest.raises(ConfigError, match="eval.seed: field 1 is a test field"):
        farm.load_config(None, ["eval.seed=1"])
    with pytest.raises(ConfigError, match="farm.estimator: .*--estimate-ema 7"):
        farm.load_config(None, ["farm.estimator=--estimate-ema 7"])
    assert farm.load_config(None, ["farm.estimator=--estimate-filter adaptive"])["farm"]["estimator"]
    cfg = farm.load_config(None, [])
    assert fields.parse(cfg["farm"]["training_fields"]) == list(range(1000, 1016))
    assert fields.role(cfg["eval"]["seed"]) == "validation"


def test_the_env_refuses_a_reserved_training_set_before_starting_anything():
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    with pytest.raises(ValueError, match="training_fields: field 2 is a test field"):
        WakeFarmVecEnv(1, "sac-mpc", training_fields="2", lcm_url="udpm://239.255.76.67:7999?ttl=0")


def test_paired_intervals_and_verdicts():
    # Student t 97.5 % points (tables): df 1, 4, 9, 19, 39
    for df, t in ((1, 12.7062), (4, 2.7764), (9, 2.2622), (19, 2.0930), (39, 2.0227)):
        assert abs(t_975(df) - t) < 2e-4
    s = summary([1.0, 2.0, 3.0, 4.0])
    assert s["mean"] == 2.5 and abs(s["std"] - 1.2909944) < 1e-6 and s["n"] == 4
    assert abs(s["ci95"] - 3.182446 * 1.2909944 / 2.0) < 1e-5
    assert verdict(0.5, 0.49, 20) == "ahead" and verdict(-0.5, 0.49, 20) == "behind"
    assert verdict(0.5, 0.5, 20) == "level" and verdict(3.0, 0.0, 1) == "level"
    a = {1: 10.0, 2: 11.0, 3: 12.0, 4: 13.5}
    b = {1: 9.0, 2: 10.1, 3: 10.9, 4: 12.6, 5: 99.0}  # field 5 has no pair: left out
    p = paired(a, b)
    assert p["n"] == 4 and abs(p["mean"] - 0.975) < 1e-12 and p["verdict"] == "ahead"
    with pytest.raises(ValueError):
        paired({1: 1.0}, {2: 1.0})
