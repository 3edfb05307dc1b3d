"""Observation and action maps of the WakeSteer trainer (paper §2.5-2.6), shared with the C policy.

Observation (the paper's s_env): per turbine i, in the farm layout's order,
    [u_1, phi_1, gamma_1, u_2, phi_2, gamma_2, ...]      (length 3 * N_T)
with u the measured rotor wind speed [m/s], phi the measured wind direction [deg] and gamma the
yaw offset [deg] — each the rolling mean over the last K 5 s measurements (WindGym's convention:
its Mes/TurbMes classes return the mean of a window of per-step samples; K = 1 is the latest
sample alone; window_mean below, the controller's observation.hpp computes the same bits) —
optionally followed by the previous action (clipped to [-1, 1]; zeros at an episode's first
decision), then mapped linearly onto [-1, 1] from these documented ranges:

    ws_mps          [0, 20]     (offset 10,  scale 1/10)
    wd_deg          [250, 290]  (offset 270, scale 1/20)
    yaw_offset_deg  [-45, 45]   (offset 0,   scale 1/45)

The map is x = (raw - offset) * scale, computed in IEEE float32 exactly as the controller's C policy
does it (controller/policy/policy.h, "Observation", obs_input = POLICY_OBS_RAW): raw, offset and
scale are rounded to float32 first, then one float32 subtraction and one float32 multiplication.
`obs_offset_scale(n)` gives those float32 arrays for the policy file, so a trained actor exported
with them sees, in the controller, bit-for-bit the observation it was trained on. The trainer then
clips to [-1, 1] (the C path does not clip; inside the ranges the two are identical, and with the
farm's 10 m/s, 260-280 deg and |gamma| <= 33 deg the ranges are not reached in practice). A
non-finite raw value (a faulty sensor) becomes 0 after normalisation.

Actions:
  SAC-MPC  a in [-1, 1]^3 -> (wd, ws, TI) by v = min + (a + 1)/2 (max - min), a clipped to [-1, 1]
           first, with
               wd_deg [255, 285], ws_mps [6, 14], ti [0.02, 0.12]
           the same formula and order of operations (float32 action widened to double) as
           policy_denormalise_inflow in policy.h; INFLOW_RANGES goes into the policy file.
  SAC-RL   a in [-1, 1]^N_T -> yaw rates a * R_MAX_DEG_S (0.5 deg/s), a clipped to [-1, 1]; the
           controller integrates them over its 10 s decision period (delta gamma = a r_max dt).
"""
from __future__ import annotations

import numpy as np

from wakesteer.common.angles import wrap180_deg, wrap360_deg

# (low, high) of each per-turbine observation input, in observation order.
OBS_RANGES = {
    "ws_mps": (0.0, 20.0),
    "wd_deg": (250.0, 290.0),
    "yaw_offset_deg": (-45.0, 45.0),
}
OBS_PER_TURBINE = 3
OBS_TAG = "raw ws,wd,yaw per turbine"  # the layout's base name in the policy file (obs_tag)
MAX_WINDOW_STEPS = 720                 # controller/core/observation.hpp kMaxObsWindowSteps

# SAC-MPC denormalisation ranges (policy file fields wd_deg_min/max, ws_mps_min/max, ti_min/max).
INFLOW_RANGES = {
    "wd_deg": (255.0, 285.0),
    "ws_mps": (6.0, 14.0),
    "ti": (0.02, 0.12),  # centred on the paper's 7 %: a fresh policy's middle estimate (a
}                        # range of 0.02-0.20 puts it at TI 0.11: -9.5 % of farm power at 270 deg)
# SAC-MPC's "correction" action (farm.inflow_action): (dwd, dws, dti) on these ranges,
# centred on 0 so that a fresh policy's middle action is the classical estimate itself. The sweep's
# room: about +3 m/s at 270 deg (docs/journal.md, estimate-sweep).
CORRECTION_RANGES = {"wd_deg": (-3.0, 3.0), "ws_mps": (-4.0, 4.0), "ti": (-0.04, 0.04)}
CORRECTION_LIMITS = {"wd_deg": 45.0, "ws_mps": 20.0, "ti": 0.5}  # inflow_estimate_t's SOURCE_CORRECTION bounds
R_MAX_DEG_S = 0.5  # SAC-RL: the controller's yaw-rate limit r_max


def check_correction_ranges(ranges: dict) -> dict:
    """Correction ranges as {"wd_deg": (lo, hi), "ws_mps": ..., "ti": ...}, each with lo < hi and
    within the message's bounds; returns a copy, raises ValueError naming what is wrong."""
    out = {}
    for k, limit in CORRECTION_LIMITS.items():
        if k not in ranges:
            raise ValueError(f"correction range {k} missing")
        lo, hi = (float(v) for v in ranges[k])
        if not (np.isfinite(lo) and np.isfinite(hi) and -limit <= lo < hi <= limit):
            raise ValueError(f"correction range {k} = ({lo:g}, {hi:g}): need -{limit:g} <= lo < hi <= {limit:g}")
        out[k] = (lo, hi)
    return out


def _per_input_offset_scale():
    off, sc = [], []
    for lo, hi in OBS_RANGES.values():
        off.append((lo + hi) / 2.0)
        sc.append(2.0 / (hi - lo))
    return off, sc


def obs_offset_scale(n_turbines: int, prev_action_dim: int = 0):
    """(obs_offset, obs_scale), float32 arrays of length 3 * n_turbines (+ prev_action_dim: offset
    0, scale 1, the action being in [-1, 1] already), for the policy file (obs_input =
    POLICY_OBS_RAW): the C policy computes x0 = (obs - obs_offset) * obs_scale."""
    off, sc = _per_input_offset_scale()
    return (np.concatenate([np.tile(np.asarray(off, dtype=np.float32), n_turbines),
                            np.zeros(prev_action_dim, np.float32)]),
            np.concatenate([np.tile(np.asarray(sc, dtype=np.float32), n_turbines),
                            np.ones(prev_action_dim, np.float32)]))


def obs_tag(window_steps: int, prev_action: bool, dt_s: float = 5.0) -> str:
    """The policy file's obs_tag for a layout: OBS_TAG, " mean <K dt>s" when K > 1,
    " +prev action" (controller/core/observation.hpp parses it)."""
    tag = OBS_TAG
    if window_steps > 1:
        tag += f" mean {int(round(window_steps * dt_s))}s"
    return tag + (" +prev action" if prev_action else "")


def window_steps_of(window_s: float, dt_s: float = 5.0) -> int:
    """A window in seconds as a whole number of measurements (>= 1)."""
    k = window_s / dt_s
    if not (window_s > 0 and abs(k - round(k)) < 1e-9 and 1 <= round(k) <= MAX_WINDOW_STEPS):
        raise ValueError(f"observation window {window_s!r} s: a positive multiple of {dt_s:g} s, "
                         f"at most {MAX_WINDOW_STEPS} measurements")
    return int(round(k))


def window_mean(ws_rows, wd_rows, yaw_rows) -> np.ndarray:
    """The raw observation (float32, 3 N_T) of a window of measurements, rows oldest first
    ([K][N_T] each): ws and yaw arithmetic means; wd the newest sample plus the mean of the
    differences to it wrapped to [-180, 180), wrapped to [0, 360). The operations and their order
    are ObsWindow::mean's (double sums oldest to newest, one division, one rounding to float), so
    the two give the same bits; with K = 1 it is the sample itself."""
    ws, wd, yaw = (np.asarray(v, dtype=np.float64) for v in (ws_rows, wd_rows, yaw_rows))
    ref = wd[-1]
    # Sums in order, oldest first, from 0.0 (as the C++ loop: 0.0 + x is x, and -0.0 becomes +0.0):
    # np.add.accumulate adds sequentially; np.sum's pairwise order would round differently.
    rows = np.stack([ws, wrap180_deg(wd - ref), yaw])                      # [3][K][N]
    rows = np.concatenate([np.zeros((3, 1) + rows.shape[2:]), rows], axis=1)
    acc_ws, acc_wd, acc_yaw = np.add.accumulate(rows, axis=1)[:, -1]
    n = float(ws.shape[0])
    x = ref + acc_wd / n
    return raw_observation(acc_ws / n, wrap360_deg(x), acc_yaw / n)


def raw_observation(ws_mps, wd_deg, yaw_offset_deg) -> np.ndarray:
    """The controller's raw observation (ControlCore::observation): per turbine (ws, wd, yaw) as
    float32, interleaved."""
    ws, wd, yaw = (np.asarray(v, dtype=np.float64) for v in (ws_mps, wd_deg, yaw_offset_deg))
    raw = np.empty(3 * ws.shape[-1], dtype=np.float32) if ws.ndim == 1 else \
        np.empty(ws.shape[:-1] + (3 * ws.shape[-1],), dtype=np.float32)
    raw[..., 0::3], raw[..., 1::3], raw[..., 2::3] = ws, wd, yaw  # float64 -> float32 rounding
    return raw


def normalise_raw(raw: np.ndarray, clip: bool = True, prev_action_dim: int = 0) -> np.ndarray:
    """(raw - offset) * scale in float32 (the C policy's formula), then optionally clipped to
    [-1, 1]; non-finite entries become 0. The last prev_action_dim entries are a previous action."""
    raw = np.asarray(raw, dtype=np.float32)
    off, sc = obs_offset_scale((raw.shape[-1] - prev_action_dim) // 3, prev_action_dim)
    with np.errstate(invalid="ignore", over="ignore"):
        x = (raw - off) * sc  # float32 - float32, then float32 * float32: one rounding each
    x = np.where(np.isfinite(x), x, np.float32(0.0)).astype(np.float32)
    return np.clip(x, -1.0, 1.0).astype(np.float32) if clip else x


def build_observation(ws_mps, wd_deg, yaw_offset_deg, clip: bool = True) -> np.ndarray:
    """The normalised observation [u1, phi1, gamma1, u2, ...] (float32) from one measurement's
    per-turbine arrays (or [..., N_T] batches)."""
    return normalise_raw(raw_observation(ws_mps, wd_deg, yaw_offset_deg), clip=clip)


def farm_wd_reference(raw_obs, n_turbines: int) -> float:
    """The farm's measured wind direction from a raw observation (float32, wd at 1, 4, 7, ...):
    turbine 0's plus the mean of the others' differences to it wrapped to [-180, 180), wrapped to
    [0, 360) — controller/core/observation.cpp farm_wd_reference, the same double operations.
    A relative SAC-MPC wind-direction action (farm.wd_action "relative") is added to it."""
    w = [float(v) for v in np.asarray(raw_obs, dtype=np.float32)[1:3 * n_turbines:3]]
    d = 0.0
    for x in w:
        d += wrap180_deg(x - w[0])
    return wrap360_deg(w[0] + d / float(n_turbines))


def denormalise_inflow(action, ranges: dict = INFLOW_RANGES):
    """SAC-MPC action (3,) -> (wd_deg, ws_mps, ti) as floats, policy_denormalise_inflow's formula:
    the action as float32, clipped to [-1, 1], widened to double, lo + (c + 1) * 0.5 * (hi - lo)."""
    a = np.asarray(action, dtype=np.float32).reshape(-1)
    if a.shape[0] != 3:
        raise ValueError(f"SAC-MPC action must have 3 components, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ValueError("SAC-MPC action is not finite")
    out = []
    for v, (lo, hi) in zip(a, (ranges["wd_deg"], ranges["ws_mps"], ranges["ti"])):
        c = -1.0 if v < -1.0 else (1.0 if v > 1.0 else float(v))
        out.append(lo + (c + 1.0) * 0.5 * (hi - lo))
    return tuple(out)


def denormalise_rates(action) -> np.ndarray:
    """SAC-RL action (N_T,) -> yaw rates [deg/s] = clip(a, -1, 1) * r_max (non-finite -> 0)."""
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    a = np.where(np.isfinite(a), a, 0.0)
    return np.clip(a, -1.0, 1.0) * R_MAX_DEG_S
