"""Export a trained actor: TorchScript, the controller's WSPOLICY v1 file, and its C source.

    python -m wakesteer.rl.export CHECKPOINT OUTDIR [--action-tag ...] [--obs-offset ...]

writes OUTDIR/actor.pt (TorchScript: deterministic action tanh(mean)*scale+bias, input and output
float32 [B, dim]), OUTDIR/policy.bin (controller/policy/policy.h, format v1), OUTDIR/policy_weights.c
(by `wakesteer-policy-tool to-c`, for cmake -DWAKESTEER_POLICY_C=...), OUTDIR/export.json.

Observation normalisation (policy.h "Observation"): with obs_input "normalised" (default) the
controller passes the trainer's normalised observation and offset/scale are 0/1; with "raw" the
file's obs_offset/obs_scale normalise physical measurements, x = (obs - offset) * scale, and the
TorchScript module applies the same step first so both take the same input.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import struct
import subprocess
import sys
import warnings
import zlib

import numpy as np

from wakesteer.common import paths

TAG_MPC_ESTIMATE = "mpc-estimate wd,ws,ti"
TAG_MPC_ESTIMATE_DWD = "mpc-estimate dwd,ws,ti"  # wd relative to the measured one (policy.h)
TAG_MPC_CORRECTION = "mpc-estimate dwd,dws,dti"   # a correction to the classical estimate (policy.h)
TAG_RL_DIRECT = "rl-direct yaw-rate"
OBS_NORMALISED, OBS_RAW = 0, 1
HEADER_BYTES = 296


def _tag(s: str, what: str) -> bytes:
    b = s.encode("ascii")
    if len(b) > 63 or any(c < 0x20 or c > 0x7E for c in b):
        raise ValueError(f"export: {what} {s!r}: at most 63 printable ASCII characters")
    return b.ljust(64, b"\0")


def policy_bytes(actor, obs_offset, obs_scale, action_tag: str, obs_tag: str, label: str,
                 obs_input: int, yaw_limit_deg: float, wd=(0.0, 0.0), ws=(0.0, 0.0),
                 ti=(0.0, 0.0)) -> bytes:
    """The WSPOLICY v1 file's bytes for a CleanRL-layout actor (fc1, fc2, fc_mean)."""
    layers = [actor.fc1, actor.fc2, actor.fc_mean]
    hidden = [layer.out_features for layer in layers[:-1]]
    obs_dim, act_dim = layers[0].in_features, layers[-1].out_features
    obs_offset = np.asarray(obs_offset, np.float32).reshape(-1)
    obs_scale = np.asarray(obs_scale, np.float32).reshape(-1)
    if obs_offset.size != obs_dim or obs_scale.size != obs_dim:
        raise ValueError(f"export: obs_offset/obs_scale need {obs_dim} values")
    head = b"WSPOLICY" + struct.pack("<10I", 1, obs_dim, act_dim, len(hidden),
                                     *(hidden + [0] * (3 - len(hidden))), 1, int(obs_input), 0)
    head += struct.pack("<7d", float(yaw_limit_deg), *map(float, wd), *map(float, ws), *map(float, ti))
    head += _tag(action_tag, "action_tag") + _tag(obs_tag, "obs_tag") + _tag(label, "label")
    assert len(head) == HEADER_BYTES
    arrays = [obs_offset, obs_scale]
    for layer in layers:
        arrays += [layer.weight.detach().cpu().numpy(), layer.bias.detach().cpu().numpy()]
    arrays += [actor.action_scale.detach().cpu().numpy(), actor.action_bias.detach().cpu().numpy()]
    body = head + b"".join(np.asarray(a, dtype="<f4").ravel().tobytes() for a in arrays)
    return body + struct.pack("<I", zlib.crc32(body))


def find_policy_tool() -> pathlib.Path:
    return paths.binary("wakesteer-policy-tool")


def write_atomic(path: pathlib.Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp.{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def export_actor(actor, outdir, *, obs_offset=None, obs_scale=None, obs_input: str = "normalised",
                 action_tag: str = TAG_MPC_ESTIMATE, obs_tag: str = "per-turbine ws,wd,yaw",
                 label: str = "", yaw_limit_deg: float = 33.0, wd=(0.0, 0.0), ws=(0.0, 0.0),
                 ti=(0.0, 0.0), c_source: bool = True, tool=None) -> dict:
    """Write actor.pt, policy.bin and (c_source) policy_weights.c into outdir; returns their paths
    and the CRC. obs_input "normalised": offset 0 / scale 1 unless given; "raw": both required."""
    outdir = pathlib.Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    actor = actor.cpu().eval()
    obs_dim = actor.fc1.in_features
    if obs_input not in ("normalised", "raw"):
        raise ValueError("export: obs_input must be 'normalised' or 'raw'")
    if obs_input == "raw" and (obs_offset is None or obs_scale is None):
        raise ValueError("export: obs_input 'raw' needs obs_offset and obs_scale")
    off = np.zeros(obs_dim, np.float32) if obs_offset is None else np.asarray(obs_offset, np.float32)
    scl = np.ones(obs_dim, np.float32) if obs_scale is None else np.asarray(obs_scale, np.float32)
    data = policy_bytes(actor, off, scl, action_tag, obs_tag, label,
                        OBS_RAW if obs_input == "raw" else OBS_NORMALISED, yaw_limit_deg, wd, ws, ti)
    bin_path = outdir / "policy.bin"
    write_atomic(bin_path, data)
    import torch  # here, not at import: the CLI's --help answers without loading torch

    from wakesteer.rl.torchscript_actor import DeterministicActor
    with warnings.catch_warnings():  # torch >= 2.9 calls TorchScript deprecated; it still works
        warnings.simplefilter("ignore", FutureWarning)
        ts = torch.jit.script(DeterministicActor(actor, off, scl))
    ts_path = outdir / "actor.pt"
    ts.save(str(ts_path))
    out = {"torchscript": str(ts_path), "policy_bin": str(bin_path),
           "crc32": f"0x{struct.unpack('<I', data[-4:])[0]:08x}", "obs_dim": obs_dim,
           "act_dim": actor.fc_mean.out_features, "action_tag": action_tag, "obs_input": obs_input,
           "label": label}
    if c_source:
        tool = pathlib.Path(tool) if tool else find_policy_tool()
        c_path = outdir / "policy_weights.c"
        r = subprocess.run([str(tool), "to-c", str(bin_path), str(c_path)], capture_output=True,
                           text=True)
        if r.returncode != 0:
            raise RuntimeError(f"export: {tool.name} to-c failed: {(r.stderr or r.stdout).strip()}")
        out["c_source"] = str(c_path)
    (outdir / "export.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def _floats(s: str | None):
    return None if s is None else [float(v) for v in s.split(",")]


def _pair(s: str | None):
    if s is None:
        return (0.0, 0.0)
    v = _floats(s)
    if len(v) != 2:
        raise argparse.ArgumentTypeError(f"expected MIN,MAX, got {s!r}")
    return tuple(v)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wakesteer.rl.export",
                                 description="Export a checkpoint's actor: TorchScript, WSPOLICY "
                                             "binary, C source.")
    ap.add_argument("checkpoint", help="a ckpt_*.pt file, or a folder (its newest checkpoint)")
    ap.add_argument("outdir", help="where actor.pt, policy.bin, policy_weights.c and export.json go")
    ap.add_argument("--action-tag", default=TAG_MPC_ESTIMATE,
                    help=f"'{TAG_MPC_ESTIMATE}' (SAC-MPC) or '{TAG_RL_DIRECT}' (SAC-RL)")
    ap.add_argument("--obs-tag", default="per-turbine ws,wd,yaw",
                    help="the observation layout the file names (policy.h obs_tag; default per-turbine ws,wd,yaw)")
    ap.add_argument("--label", default=None, help="default: run name, git revision, step")
    ap.add_argument("--obs-input", choices=["normalised", "raw"], default="normalised",
                    help="what the controller passes: the normalised observation, or raw measurements that "
                         "--obs-offset / --obs-scale normalise (default normalised)")
    ap.add_argument("--obs-offset", help="comma-separated, obs_dim values")
    ap.add_argument("--obs-scale", help="comma-separated, obs_dim values")
    ap.add_argument("--yaw-limit-deg", type=float, default=33.0, help="the yaw limit the policy was trained with [deg] (default 33)")
    ap.add_argument("--wd-range", type=_pair, default=(0.0, 0.0), metavar="MIN,MAX",
                    help="SAC-MPC: the wd action's denormalisation range [deg] (0,0 where unused)")
    ap.add_argument("--ws-range", type=_pair, default=(0.0, 0.0), metavar="MIN,MAX",
                    help="SAC-MPC: the ws action's range [m/s] (0,0 where unused)")
    ap.add_argument("--ti-range", type=_pair, default=(0.0, 0.0), metavar="MIN,MAX",
                    help="SAC-MPC: the TI action's range (0,0 where unused)")
    ap.add_argument("--no-c", action="store_true", help="skip the C source")
    a = ap.parse_args(argv)
    import torch  # after the arguments: --help and a usage error answer without loading torch

    from wakesteer.rl import checkpoint as ckpt
    from wakesteer.rl.sac import Actor
    try:
        p = pathlib.Path(a.checkpoint)
        if p.is_dir():
            p, ck = ckpt.load_latest(p)
            if ck is None:
                raise FileNotFoundError(f"export: no checkpoint in {a.checkpoint}")
        else:
            ck = torch.load(p, map_location="cpu", weights_only=False)
        ag = ck["agent"]
        obs_dim, act_dim = ag["dims"]
        sd = ag["actor"]
        actor = Actor(obs_dim, act_dim, -np.ones(act_dim), np.ones(act_dim),
                      hidden=sd["fc1.weight"].shape[0])
        actor.load_state_dict(sd)
        label = a.label
        if label is None:
            cfg = ck.get("config") or {}
            name = (cfg.get("run") or {}).get("name", "")
            run_json = pathlib.Path(p).resolve().parent.parent / "run.json"  # the run's revision
            try:
                rev = json.loads(run_json.read_text())["git_revision"]
            except (OSError, ValueError, KeyError):
                from wakesteer.rl.config import git_revision
                rev = git_revision()
            label = f"{name} {rev[:10]} step {ck['train']['env_steps']}"[:63]
        out = export_actor(actor, a.outdir, obs_offset=_floats(a.obs_offset),
                           obs_scale=_floats(a.obs_scale), obs_input=a.obs_input,
                           action_tag=a.action_tag, obs_tag=a.obs_tag, label=label,
                           yaw_limit_deg=a.yaw_limit_deg, wd=a.wd_range, ws=a.ws_range,
                           ti=a.ti_range, c_source=not a.no_c)
    except (OSError, ValueError, RuntimeError, KeyError) as e:
        msg = str(e).replace("\n", " ")
        print(msg if msg.startswith("export:") else f"export: {msg}", file=sys.stderr)
        return 1
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
