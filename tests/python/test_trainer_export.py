"""Trainer export: TorchScript vs the controller's C policy (binary file and compiled-in C source)."""
import json
import shutil
import struct
import subprocess
import warnings
import zlib

import numpy as np
import pytest

from conftest import BUILD_DIR, REPO_ROOT


torch = pytest.importorskip("torch")
torch.set_num_threads(1)

from wakesteer.rl import export, loop, sac  # noqa: E402

POLICY_DIR = REPO_ROOT / "controller" / "policy"
# The policy tool's units (controller/policy/CMakeLists.txt): inference, file, emitter, random nets.
POLICY_UNITS = ("policy", "policy_file", "policy_emit", "policy_random")
TOOL = BUILD_DIR / "controller" / "policy" / "wakesteer-policy-tool"


def _tool():
    if not TOOL.is_file():
        pytest.fail(f"{TOOL} missing: run `tools/wakesteer build` first")
    return TOOL


def _random_actor(obs_dim=9, act_dim=3, seed=0):
    torch.manual_seed(seed)
    low = -np.linspace(1.0, 2.0, act_dim)
    high = np.linspace(0.5, 3.0, act_dim)  # non-trivial action_scale and action_bias
    actor = sac.Actor(obs_dim, act_dim, low, high)
    with torch.no_grad():  # CleanRL's init gives small means; widen so tanh is not only linear
        actor.fc_mean.weight.mul_(8.0)
    return actor


def _c_eval(tool, policy, obs):
    text = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in obs) + "\n"
    r = subprocess.run([str(tool), "eval", str(policy)], input=text, capture_output=True,
                       text=True, check=True)
    return np.array([[float(v) for v in line.split()] for line in r.stdout.splitlines()])


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    actor = _random_actor()
    rng = np.random.default_rng(5)
    offset = rng.uniform(-0.2, 0.2, 9).astype(np.float32)
    scale = rng.uniform(0.5, 1.5, 9).astype(np.float32)
    info = export.export_actor(actor, out, obs_offset=offset, obs_scale=scale, obs_input="raw",
                               action_tag=export.TAG_MPC_ESTIMATE, label="test export",
                               yaw_limit_deg=30.0, wd=(255, 285), ws=(6, 14), ti=(0.02, 0.2),
                               tool=_tool())
    obs = rng.uniform(-1.5, 1.5, (1000, 9)).astype(np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        ts = torch.jit.load(info["torchscript"])
    with torch.no_grad():
        ref = ts(torch.from_numpy(obs)).numpy().astype(np.float64)
    return info, actor, obs, ref, offset, scale


def test_binary_layout_and_crc(exported):
    info, actor, *_ = exported
    data = open(info["policy_bin"], "rb").read()
    assert data[:8] == b"WSPOLICY"
    P = 2 * 9 + (9 * 256 + 256) + (256 * 256 + 256) + (256 * 3 + 3) + 2 * 3
    assert len(data) == 300 + 4 * P
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4])
    meta = json.loads(subprocess.run([str(_tool()), "info", info["policy_bin"]], check=True,
                                     capture_output=True, text=True).stdout)
    assert meta["obs_dim"] == 9 and meta["act_dim"] == 3 and meta["hidden"] == [256, 256]
    assert meta["obs_input"] == "raw" and meta["crc32"] == info["crc32"]
    assert meta["action_tag"] == "mpc-estimate wd,ws,ti" and meta["yaw_limit_deg"] == 30.0
    assert meta["wd_deg"] == [255, 285] and meta["label"] == "test export"


def test_torchscript_matches_actor(exported):
    _, actor, obs, ref, offset, scale = exported
    with torch.no_grad():
        direct = actor.deterministic((torch.from_numpy(obs) - torch.from_numpy(offset))
                                     * torch.from_numpy(scale)).numpy()
    assert np.array_equal(direct, ref.astype(np.float32))


def test_parity_binary_file(exported):
    info, _, obs, ref, *_ = exported
    got = _c_eval(_tool(), info["policy_bin"], obs)
    assert got.shape == ref.shape
    diff = float(np.max(np.abs(got - ref)))
    print(f"export parity (binary file): max abs diff {diff:.3g} over {len(obs)} observations")
    assert diff <= 1e-5


def test_parity_compiled_c_source(exported, tmp_path):
    """The generated C source compiled into the policy tool (-DWAKESTEER_POLICY_C's build, the
    same flags: C99, -ffp-contract=off) gives the binary file's actions bit for bit."""
    info, _, obs, ref, *_ = exported
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler")
    exe = tmp_path / "policy-tool-builtin"
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror",
                    "-I", str(POLICY_DIR), *(str(POLICY_DIR / f"{unit}.c") for unit in POLICY_UNITS),
                    info["c_source"], str(POLICY_DIR / "policy_tool.c"), "-o", str(exe), "-lm"], check=True)
    got = _c_eval(exe, "--builtin", obs)
    assert np.array_equal(got, _c_eval(_tool(), info["policy_bin"], obs))
    assert float(np.max(np.abs(got - ref))) <= 1e-5


def test_cli_from_checkpoint(tmp_path, capsys):
    from wakesteer.rl import checkpoint
    agent = sac.Agent(9, 3, -np.ones(3), np.ones(3), dict(_sac_cfg()))
    rb = sac.ReplayBuffer(9, 3, 16)
    st = loop.TrainState(0)
    checkpoint.save_checkpoint(tmp_path / "ck", agent, rb, st, keep=1)
    assert export.main([str(tmp_path / "ck"), str(tmp_path / "out"), "--action-tag",
                        export.TAG_RL_DIRECT, "--yaw-limit-deg", "25"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("torchscript", "policy_bin", "c_source"):
        assert (tmp_path / "out" / pathlib_name(out[k])).is_file()
    meta = json.loads(subprocess.run([str(_tool()), "info", out["policy_bin"]], check=True,
                                     capture_output=True, text=True).stdout)
    assert meta["action_tag"] == "rl-direct yaw-rate" and meta["obs_input"] == "normalised"


def test_bad_tag_refused(tmp_path):
    with pytest.raises(ValueError, match="action_tag"):
        export.export_actor(_random_actor(), tmp_path, action_tag="x" * 64, c_source=False)
    with pytest.raises(ValueError, match="raw"):
        export.export_actor(_random_actor(), tmp_path, obs_input="raw", c_source=False)


def pathlib_name(p):
    import pathlib
    return pathlib.Path(p).name


def _sac_cfg():
    from wakesteer.rl import config
    return config.SAC_DEFAULTS
