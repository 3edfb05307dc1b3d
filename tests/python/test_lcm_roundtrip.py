"""The LCM message set across languages: Python's generated types against the generated C code.

The C side is `lcm_codec_tool` (tests/lcm/lcm_codec_tool.c), built at
<build>/tests/lcm/lcm_codec_tool. Every message type is filled with random values (full integer
ranges, extreme and non-finite doubles), encoded in Python and decoded in C, and encoded in C from
arguments and decoded in Python; all fields are compared, and the bytes must be identical.
Truncated and foreign bytes must be refused cleanly (exit 2, no crash), and the C checks must
refuse counts above the documented maxima. One live test sends messages both ways over LCM; it
runs only inside a private network namespace, which it recognises by LCM_DEFAULT_URL being set
to a udpm URL with ttl=0 (the project's test runner does that; docs/design.md, "LCM on one machine").
"""
import json
import math
import os
import random
import re
import select
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
N_RANDOM = 12  # random messages per type and direction


@pytest.fixture(scope="session")
def msgs(build_dir):
    try:
        import wakesteer_msgs
    except ImportError as exc:
        pytest.fail(f"generated types missing under {build_dir}/lcm_types/python "
                    f"(build target wakesteer_lcm_python): {exc}")
    return wakesteer_msgs


@pytest.fixture(scope="session")
def tool(build_dir):
    path = build_dir / "tests" / "lcm" / "lcm_codec_tool"
    if not path.is_file():
        pytest.fail(f"{path} missing: build with WAKESTEER_BUILD_TESTS=ON (target lcm_codec_tool)")
    return path


def run_tool(tool, *args, data=b""):
    proc = subprocess.run([str(tool), *args], input=data, capture_output=True, timeout=30)
    assert proc.returncode >= 0, f"lcm_codec_tool {args[:2]} died of signal {-proc.returncode}"
    return proc


def type_names(tool):
    return run_tool(tool, "list").stdout.decode().split()


def schema(tool, name):
    """[{"name": "header.seq", "kind": "i64", "len": 0}, ...] from the C field table."""
    return json.loads(run_tool(tool, "schema", name).stdout)


def python_types(msgs):
    return {n: t for n, t in vars(msgs).items() if isinstance(t, type) and hasattr(t, "_get_packed_fingerprint")}


def flatten(msg, prefix=""):
    """An lcm-gen object as {"header.seq": 3, "ws_mps": [...], ...}."""
    out = {}
    for slot in msg.__slots__:
        value = getattr(msg, slot)
        if hasattr(value, "__slots__"):
            out.update(flatten(value, f"{prefix}{slot}."))
        else:
            out[prefix + slot] = list(value) if isinstance(value, (list, tuple)) else value
    return out


def flatten_json(obj, prefix=""):
    out = {}
    for key, value in obj.items():
        if isinstance(value, dict):
            out.update(flatten_json(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def same(a, b):
    if isinstance(a, list) or isinstance(b, list):
        return isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def assert_same(got, want):
    assert sorted(got) == sorted(want)
    bad = [k for k in want if not same(got[k], want[k])]
    assert not bad, {k: (got[k], want[k]) for k in bad[:3]}


def random_double(rng):
    r = rng.random()
    if r < 0.03:
        return rng.choice([math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7976931348623157e308])
    return rng.uniform(-1.0, 1.0) * 10.0 ** rng.randint(-12, 12)


def random_value(kind, rng):
    if kind == "f64":
        return random_double(rng)
    bits = {"i8": 8, "i32": 32, "i64": 64}[kind]
    return rng.randint(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)


def set_field(msg, name, value):
    *path, last = name.split(".")
    for part in path:
        msg = getattr(msg, part)
    setattr(msg, last, value)


def random_message(cls, fields, rng):
    msg = cls()
    for f in fields:
        value = [random_value(f["kind"], rng) for _ in range(f["len"])] if f["len"] else random_value(f["kind"], rng)
        set_field(msg, f["name"], value)
    return msg


def as_args(msg):
    """name=value arguments of lcm_codec_tool encode (repr: exact doubles, nan, inf)."""
    args = []
    for name, value in flatten(msg).items():
        values = value if isinstance(value, list) else [value]
        args.append(f"{name}=" + ",".join(repr(v) for v in values))
    return args


def test_c_and_python_have_the_same_types_and_fields(msgs, tool):
    py = python_types(msgs)
    assert sorted(type_names(tool)) == sorted(py)
    for name in py:
        fields = schema(tool, name)
        defaults = flatten(py[name]())
        assert [f["name"] for f in fields] == list(defaults), name  # same fields, same order
        for f in fields:
            default = defaults[f["name"]]
            if f["len"]:
                assert isinstance(default, list) and len(default) == f["len"], f
                default = default[0]
            assert isinstance(default, float) == (f["kind"] == "f64"), f


def test_every_type_carries_the_header(msgs):
    for name, cls in python_types(msgs).items():
        if name != "header_t":
            assert cls.__slots__[0] == "header" and isinstance(cls().header, msgs.header_t), name


def test_python_encodes_c_decodes(msgs, tool):
    rng = random.Random(20240611)
    for name, cls in python_types(msgs).items():
        fields = schema(tool, name)
        for _ in range(N_RANDOM):
            msg = random_message(cls, fields, rng)
            proc = run_tool(tool, "decode", name, data=msg.encode())
            assert proc.returncode == 0, proc.stderr.decode()
            assert_same(flatten_json(json.loads(proc.stdout)), flatten(msg))


def test_c_encodes_python_decodes(msgs, tool):
    rng = random.Random(7)
    for name, cls in python_types(msgs).items():
        fields = schema(tool, name)
        for _ in range(N_RANDOM):
            msg = random_message(cls, fields, rng)
            proc = run_tool(tool, "encode", name, *as_args(msg))
            assert proc.returncode == 0, proc.stderr.decode()
            assert proc.stdout == msg.encode(), name  # byte for byte
            assert_same(flatten(cls.decode(proc.stdout)), flatten(msg))


def test_truncated_and_foreign_bytes_are_refused(msgs, tool):
    rng = random.Random(3)
    types = python_types(msgs)
    for name, cls in types.items():
        data = random_message(cls, schema(tool, name), rng).encode()
        cuts = sorted({0, 1, 7, 8, 9, len(data) // 2, len(data) - 1, *rng.sample(range(len(data)), 5)})
        for n in cuts:
            assert run_tool(tool, "decode", name, data=data[:n]).returncode == 2, (name, n)
            with pytest.raises(Exception):
                cls.decode(data[:n])
        assert run_tool(tool, "decode", name, data=data + b"\0").returncode == 2  # trailing byte
        assert run_tool(tool, "decode", name, data=bytes(rng.getrandbits(8) for _ in data)).returncode == 2
        other = types["header_t" if name != "header_t" else "inflow_truth_t"]()
        assert run_tool(tool, "decode", name, data=other.encode()).returncode == 2
        with pytest.raises(ValueError):
            cls.decode(other.encode())


def valid_measurements(msgs, n):
    m = msgs.farm_measurements_t()
    m.header.run_id, m.header.env_id, m.header.episode, m.header.seq, m.header.t_s = 5, 2, 1, 10, 50.0
    m.n_turbines = n
    size = m.MAX_TURBINES
    m.ws_mps, m.wd_deg, m.yaw_offset_deg = [10.0] * size, [270.0] * size, [20.0] * size
    m.nacelle_heading_deg, m.power_w, m.status = [250.0] * size, [6.849e6] * size, [m.STATUS_OK] * size
    return m


def check(tool, msg):
    proc = run_tool(tool, "check", type(msg).__name__, data=msg.encode())
    return proc.returncode, json.loads(proc.stdout)["name"]


def test_c_check_enforces_maxima(msgs, tool):
    max_t = msgs.farm_measurements_t.MAX_TURBINES
    assert max_t == msgs.yaw_command_t.MAX_TURBINES == msgs.sim_control_t.MAX_TURBINES == 128
    assert check(tool, valid_measurements(msgs, 3)) == (0, "OK")
    assert check(tool, valid_measurements(msgs, max_t)) == (0, "OK")
    assert check(tool, valid_measurements(msgs, max_t + 1)) == (3, "BAD_COUNT")
    assert check(tool, valid_measurements(msgs, 0)) == (3, "BAD_COUNT")
    m = valid_measurements(msgs, 3)
    m.status[1] = 1 << 10
    assert check(tool, m) == (3, "BAD_ENUM")

    c = msgs.yaw_command_t()
    c.mode, c.n_turbines = c.MODE_MPC, max_t
    c.yaw_offset_deg, c.valid = [15.0] * max_t, [1] * max_t
    assert check(tool, c) == (0, "OK")
    c.n_turbines = max_t + 1
    assert check(tool, c) == (3, "BAD_COUNT")
    c.header.env_id = msgs.header_t.MAX_ENVS
    assert check(tool, c) == (3, "BAD_HEADER")


def valid_snapshot(msgs, nx, ny):
    """A valid nx x ny flow_snapshot_t: row-major ws_mps[j * nx + i], one slightly negative value."""
    f = msgs.flow_snapshot_t()
    f.header.run_id, f.header.env_id, f.header.episode, f.header.seq, f.header.t_s = 5, 2, 1, 3, 120.0
    f.ack_seq, f.nx, f.ny = 9, nx, ny
    f.x0_m, f.dx_m, f.y0_m, f.dy_m, f.z_m = -378.0, 25.0, -630.0, 20.0, 119.0
    f.ws_mps = [0.0] * f.MAX_POINTS
    for j in range(ny):
        for i in range(nx):
            f.ws_mps[j * nx + i] = 10.0 - 0.001 * i + 0.001 * j
    f.ws_mps[1] = -0.4  # inside a near wake the engineering flow can be slightly negative
    return f


def with_fields(msg, **fields):
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


def test_c_check_flow_snapshot(msgs, tool):
    max_p = msgs.flow_snapshot_t.MAX_POINTS
    assert max_p == 4096
    assert len(msgs.flow_snapshot_t().ws_mps) == max_p
    assert check(tool, valid_snapshot(msgs, 64, 64)) == (0, "OK")
    assert check(tool, valid_snapshot(msgs, max_p, 1)) == (0, "OK")
    assert check(tool, valid_snapshot(msgs, 1, 1)) == (0, "OK")
    assert len(valid_snapshot(msgs, 64, 64).encode()) == 32868  # ~33 kB, one LCM datagram
    for nx, ny in [(64, 65), (max_p + 1, 1), (1, max_p + 1), (max_p, max_p), (0, 10), (10, 0), (-64, -64)]:
        assert check(tool, with_fields(valid_snapshot(msgs, 1, 1), nx=nx, ny=ny)) == (3, "BAD_COUNT"), (nx, ny)

    f = valid_snapshot(msgs, 10, 5)
    f.ws_mps[49] = math.nan  # last used entry
    assert check(tool, f) == (3, "NOT_FINITE")
    f.ws_mps[49], f.ws_mps[50] = 8.0, math.nan  # beyond nx * ny: ignored
    assert check(tool, f) == (0, "OK")
    f.ws_mps[0] = -20.5
    assert check(tool, f) == (3, "OUT_OF_RANGE")
    f.ws_mps[0] = 100.5
    assert check(tool, f) == (3, "OUT_OF_RANGE")
    for field, value, want in [("dx_m", 0.0, "OUT_OF_RANGE"), ("dx_m", -25.0, "OUT_OF_RANGE"),
                               ("dy_m", 0.0, "OUT_OF_RANGE"), ("dx_m", math.nan, "NOT_FINITE"),
                               ("dy_m", math.inf, "NOT_FINITE"), ("x0_m", math.nan, "NOT_FINITE"),
                               ("y0_m", -math.inf, "NOT_FINITE"), ("z_m", math.nan, "NOT_FINITE"),
                               ("ack_seq", -1, "BAD_HEADER")]:
        assert check(tool, with_fields(valid_snapshot(msgs, 64, 64), **{field: value})) == (3, want), field


def test_c_check_snapshot_command_and_reply(msgs, tool):
    c = msgs.sim_control_t()
    c.header.env_id, c.header.seq, c.cmd = 1, 8, c.CMD_SNAPSHOT
    assert check(tool, c) == (0, "OK")
    c.header.env_id = msgs.header_t.ENV_ALL  # only CMD_CLOSE may address all envs
    assert check(tool, c) == (3, "BAD_HEADER")
    c.header.env_id, c.cmd = 1, c.CMD_FAILURE + 1
    assert check(tool, c) == (3, "BAD_ENUM")

    s = msgs.sim_state_t()
    s.header.env_id, s.ack_seq, s.ack_cmd = 1, 8, msgs.sim_control_t.CMD_SNAPSHOT
    s.state, s.meas_seq, s.dt_s, s.n_turbines = s.STATE_READY, 4, 5.0, 3
    assert check(tool, s) == (0, "OK")
    s.ack_cmd = msgs.sim_control_t.CMD_FAILURE + 1
    assert check(tool, s) == (3, "BAD_ENUM")


def test_channel_names_agree_between_c_and_python(msgs):
    from wakesteer_msgs import channels

    header = (REPO / "lcm_types" / "include" / "wakesteer_msgs" / "channels.h").read_text()
    in_c = dict(re.findall(r'#define\s+WAKESTEER_CHANNEL_(\w+)\s+"([^"]+)"', header))
    in_py = {k: v for k, v in vars(channels).items() if k.isupper() and isinstance(v, str)}
    assert in_c == in_py
    assert len(set(in_py.values())) == len(in_py)
    assert sorted(channels.BY_TYPE) == sorted(set(python_types(msgs)) - {"header_t"})
    assert set(channels.BY_TYPE.values()) == set(in_py.values())


# --- live pub/sub over LCM, inside the caller's private network namespace --------------------

def lcm_url_or_skip():
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if not url:
        pytest.skip("LCM_DEFAULT_URL unset: run pytest inside a private network namespace "
                    "(docs/design.md, `unshare -n`) with LCM_DEFAULT_URL=udpm://...?ttl=0")
    if not url.startswith("udpm://") or "ttl=0" not in url:
        pytest.skip(f"LCM_DEFAULT_URL={url!r} is not a udpm URL with ttl=0: refusing to send")
    return url


def read_line(proc, timeout_s):
    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    assert ready, "lcm_codec_tool listen: no output"
    return proc.stdout.readline().decode()


def test_live_pubsub_between_c_and_python(msgs, tool):
    lcm_url_or_skip()
    lcm = pytest.importorskip("lcm", reason="the Python lcm package is needed for the live test")
    lc = lcm.LCM()
    channel = f"WAKESTEER_TEST_{os.getpid()}"  # own channel: no cross-talk with other tests

    # Python publishes, C receives.
    sent = valid_measurements(msgs, 3)
    proc = subprocess.Popen([str(tool), "listen", "farm_measurements_t", channel + "_MEAS", "1", "10"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert read_line(proc, 10).strip() == "ready"
        lc.publish(channel + "_MEAS", sent.encode())
        received = json.loads(read_line(proc, 10))
        assert proc.wait(timeout=10) == 0, proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert_same(flatten_json(received), flatten(sent))

    # C publishes, Python receives.
    got = []
    lc.subscribe(channel + "_CMD", lambda _channel, data: got.append(msgs.yaw_command_t.decode(data)))
    pub = run_tool(tool, "publish", "yaw_command_t", channel + "_CMD",
                   "header.run_id=5", "header.seq=11", "header.t_s=55", "meas_seq=10", "mode=2",
                   "n_turbines=3", "yaw_offset_deg=20,15,0", "valid=1,1,1")
    assert pub.returncode == 0, pub.stderr.decode()
    deadline = time.monotonic() + 10
    while not got and time.monotonic() < deadline:
        lc.handle_timeout(100)
    assert got, "no yaw_command_t received from lcm_codec_tool publish"
    cmd = got[0]
    assert (cmd.header.run_id, cmd.header.seq, cmd.header.t_s, cmd.meas_seq, cmd.mode) == (5, 11, 55.0, 10, cmd.MODE_MPC)
    assert list(cmd.yaw_offset_deg[:3]) == [20.0, 15.0, 0.0] and list(cmd.valid[:3]) == [1, 1, 1]


def test_live_flow_snapshot_from_c_to_python(msgs, tool):
    """A full-size flow_snapshot_t (~33 kB) crosses LCM in one piece with the default buffers."""
    lcm_url_or_skip()
    lcm = pytest.importorskip("lcm", reason="the Python lcm package is needed for the live test")
    lc = lcm.LCM()
    channel = f"WAKESTEER_TEST_{os.getpid()}_FLOW"
    sent = valid_snapshot(msgs, 64, 64)
    got = []
    lc.subscribe(channel, lambda _channel, data: got.append(msgs.flow_snapshot_t.decode(data)))
    pub = run_tool(tool, "publish", "flow_snapshot_t", channel, *as_args(sent))
    assert pub.returncode == 0, pub.stderr.decode()
    deadline = time.monotonic() + 10
    while not got and time.monotonic() < deadline:
        lc.handle_timeout(100)
    assert got, "no flow_snapshot_t received from lcm_codec_tool publish"
    assert_same(flatten(got[0]), flatten(sent))
    assert check(tool, got[0]) == (0, "OK")
