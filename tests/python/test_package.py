"""`pip install .` gives a package that works without the clone: the wheel pip builds holds the
Python parts, the simulator's and controller's binaries (finding libwake beside them) and the
generated message types, and an env made from it runs the wheel's own processes from a folder
outside the clone. The wheel is built as pip builds it (PEP 517, scikit-build-core driving the
project's CMake: the C/C++ compile is most of this test's time); its build folder is kept under
the build directory so that a rerun is incremental."""
import json
import os
import pathlib
import site
import subprocess
import sys
import zipfile

import pytest

from conftest import BUILD_DIR, REPO_ROOT


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("WAKESTEER_BUILD_DIR", "PYTHONPATH")}
    env["CMAKE_BUILD_PARALLEL_LEVEL"] = os.environ.get("WAKESTEER_JOBS", "2")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(REPO_ROOT),
                           f"-Cbuild-dir={BUILD_DIR / 'wheel-build'}"], env=env, capture_output=True, text=True,
                          timeout=1800)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    wheels = list(out.glob("wakesteer-*.whl"))
    assert len(wheels) == 1, wheels
    target = out / "site"
    with zipfile.ZipFile(wheels[0]) as z:
        names = set(z.namelist())
        z.extractall(target)
    for p in (target / "wakesteer" / "bin").iterdir():  # zip keeps no mode bits in extractall
        p.chmod(0o755)
    return target, names


def test_the_wheel_holds_every_part(installed_wheel):
    _, names = installed_wheel
    for part in ("wakesteer/__init__.py", "wakesteer/common/paths.py", "wakesteer/envs/multiagent.py",
                 "wakesteer/envs/farm_env.py", "wakesteer/rl/sac.py", "wakesteer/rl/configs/sac-mpc.toml",
                 "wakesteer/libwake/__init__.py", "wakesteer/steady/windrose.py", "wakesteer/steady/aep.py",
                 "wakesteer/steady/data/hornsrev1_wind_rose.csv", "wakesteer/evaluation/eval.py", "wakesteer/bin/wakesteer-sim", "wakesteer/bin/wakesteer-controller",
                 "wakesteer/bin/wakesteer-policy-tool", "wakesteer/lib/libwake.so.0", "wakesteer/_build.py",
                 "wakesteer_msgs/__init__.py", "wakesteer_msgs/farm_measurements_t.py"):
        assert part in names, part
    assert not [n for n in names if n.startswith(("include/", "lib/", "share/")) or "__pycache__" in n]


def _python_of_the_wheel(target: pathlib.Path, code: str, cwd: pathlib.Path):
    """The venv's Python without its site-packages' .pth files (-S: the editable install's finder
    stays out), the wheel first on the path, then the venv's dependencies (torch, gymnasium, lcm)."""
    deps = [p for p in site.getsitepackages() if p.endswith("site-packages")]
    env = {k: v for k, v in os.environ.items() if k not in ("WAKESTEER_BUILD_DIR", "PYTHONPATH", "LCM_DEFAULT_URL")}
    env["PYTHONPATH"] = os.pathsep.join([str(target), *deps])
    return subprocess.run([sys.executable, "-S", "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def test_the_installed_wheel_runs_an_env_outside_the_clone(installed_wheel, tmp_path):
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    target, _ = installed_wheel
    code = """
import json, gymnasium as gym, wakesteer, wakesteer.common.paths as paths, wakesteer.libwake as lw
info = paths.describe()
m = lw.WakeModel(); m.set_layout([0, 891.5, 1783], [0, 0, 0])
p = m.evaluate(ws_mps=10, wd_deg=270, ti=0.07, yaw_deg=[0, 0, 0]).power_w
env = gym.make("WakeSteer/FarmYaw-v0", episode_s=100.0)
obs, _ = env.reset(seed=1)
obs, r, *_ = env.step(env.action_space.sample())
env.close()
print(json.dumps({"paths": info, "power_w": list(map(float, p)), "reward": r, "file": wakesteer.__file__}))
"""
    proc = _python_of_the_wheel(target, code, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(str(target)) and out["paths"]["build_dir"] is None
    assert all(v.startswith(str(target / "wakesteer" / "bin")) for v in out["paths"]["binaries"].values())
    assert out["paths"]["libwake"].startswith(str(target / "wakesteer" / "lib"))
    assert abs(out["power_w"][0] - 6849310.0) < 1.0 and out["reward"] > 0.1
