"""The firmware-style controller build: a trained actor exported as C source and compiled into the
controller with CMake (-DWAKESTEER_POLICY_C=...). The built controller runs the policy with no
policy file, exactly as the normal build runs the same policy from its WSPOLICY file."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO_ROOT

torch = pytest.importorskip("torch")
torch.set_num_threads(1)

from wakesteer.rl import farm, sac  # noqa: E402


def _eval(build_dir, port, *args):
    env = dict(os.environ, LCM_DEFAULT_URL=f"udpm://239.255.76.67:{port}?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", *args], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _c_eval(tool, policy, obs):
    text = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in obs) + "\n"
    r = subprocess.run([str(tool), "eval", str(policy)], input=text, capture_output=True, text=True, check=True)
    return np.array([[float(v) for v in line.split()] for line in r.stdout.splitlines()])


def test_controller_built_with_generated_c_source(build_dir, tmp_path):
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    if not shutil.which("cmake") or not shutil.which("ninja"):
        pytest.fail("cmake and ninja are needed (tools/wakesteer setup installs them)")
    torch.manual_seed(3)
    actor = sac.Actor(9, 3, -np.ones(3), np.ones(3))
    with torch.no_grad():  # a policy whose estimate moves with the observation
        actor.fc_mean.weight.mul_(4.0)
    info = farm.export_policy(actor, "sac-mpc", tmp_path / "policy", label="firmware test")

    fw = tmp_path / "build-fw"
    cfg = subprocess.run(["cmake", "-S", str(REPO_ROOT), "-B", str(fw), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                          f"-DWAKESTEER_POLICY_C={info['c_source']}"], capture_output=True, text=True)
    assert cfg.returncode == 0, cfg.stdout[-2000:] + cfg.stderr[-2000:]
    assert "compiling in the policy" in cfg.stdout
    b = subprocess.run(["cmake", "--build", str(fw), "-j", os.environ.get("WAKESTEER_JOBS", "2"), "--target",
                        "wakesteer-controller", "wakesteer-policy-tool"], capture_output=True, text=True)
    assert b.returncode == 0, b.stdout[-3000:] + b.stderr[-2000:]

    # The compiled-in weights are the file's, bit for bit.
    obs = np.random.default_rng(2).uniform([0, 250, -45] * 3, [20, 290, 45] * 3, (200, 9)).astype(np.float32)
    tool_fw = fw / "controller" / "policy" / "wakesteer-policy-tool"
    tool = build_dir / "controller" / "policy" / "wakesteer-policy-tool"
    assert np.array_equal(_c_eval(tool_fw, "--builtin", obs), _c_eval(tool, info["policy_bin"], obs))

    # Closed loop: the firmware controller (no --policy) against the normal one with the file.
    mix = tmp_path / "bin"  # the normal simulator beside the firmware controller
    (mix / "simulator" / "process").mkdir(parents=True)
    (mix / "controller" / "process").mkdir(parents=True)
    os.symlink(build_dir / "simulator" / "process" / "wakesteer-sim", mix / "simulator" / "process" / "wakesteer-sim")
    os.symlink(fw / "controller" / "process" / "wakesteer-controller",
               mix / "controller" / "process" / "wakesteer-controller")
    common = ["--controller", "mpc-policy", "--wd", "268", "--burn-in", "300", "--duration", "300", "--seed", "2"]
    fw_run = _eval(mix, 7911, *common, "--policy", "builtin")["cases"][0]
    file_run = _eval(build_dir, 7912, *common, "--policy", info["policy_bin"])["cases"][0]
    assert fw_run["mean_farm_power_w"] == file_run["mean_farm_power_w"]
    assert fw_run["yaw_deg_max_abs"] == file_run["yaw_deg_max_abs"] > 1.0  # the policy did steer
    # and without either, the normal build refuses mpc-policy with one clear line
    env = dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7913?ttl=0")
    r = subprocess.run([str(build_dir / "controller" / "process" / "wakesteer-controller"), "--mode", "mpc-policy"],
                       capture_output=True, text=True, env=env, timeout=30)
    assert r.returncode != 0 and "needs --policy FILE" in r.stderr
