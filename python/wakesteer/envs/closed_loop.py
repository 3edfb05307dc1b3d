"""Closed-loop evaluation: a controller mode against the simulator, both as LCM processes, lockstep.

The paper's protocol (§3): one env per case (wind direction), constant inflow, greedy control for
the burn-in, then the controller for `duration_s`; per case the mean farm and turbine power over
the duration, V30 (% of turbine 5 s samples with |yaw| > 30 deg), the largest |yaw| and the
simulator's late commands. With traces: every 5 s sample of the duration (t, yaw and power per
turbine, the true inflow) and the inflow each MPC solve used (truth, the trainer's estimate or the
C policy's, from controller_status_t) — what the figures plot. The MPC modes report in any case
`estimate_abs_error`: the mean |inflow the MPC used - truth| over the solves after the burn-in (wd
wrapped), per quantity, over all cases and per case — the truth for mpc-ideal (0), the controller's
own estimate for mpc-measured, the policy's for mpc-policy. lut reads the shipped table
(models/lut/row3.json, the controller's default) or the one given.

`run_cases` is used by `tools/wakesteer eval` (python/wakesteer/evaluation/eval.py), by the trainer's periodic evaluation
(farm.py: the exported policy in the controller's C path, mpc-policy / rl-policy, against greedy on
the same seeds) and by the demo. It needs an LCM URL with ttl=0 (a private namespace), on a port of
its own unless share_url (several experiments on one bus: the run ids keep them apart). attach=ID
starts no process: it drives the simulator and controller of run ID already listening on `url`
as given (any ttl: across hosts on purpose). lcm_log=FILE records the run (lcmlog.py, an LCM log)
for python/wakesteer/evaluation/replay.py. failures=[{"kind": "yaw-stuck", "turbine": 1, "t_start_s": 600, ...}] injects
them into every env (sim_control_t CMD_FAILURE, after the handshake); each case then reports when
the controller's plausibility checks first flagged each fault (controller_status_t.turbine_fault)
and when each fallback first acted. Resets are repeated (a new episode each) until the controller answers the
t = 0 measurement, so a controller that subscribed late costs a reset, not the run. The result
names the commands sent again (`lcm_retransmits`) and the bad messages dropped per channel
(`lcm_bad_messages`: malformed, wrong fingerprint, another run's; signed runs also no signature, bad
MAC, replayed, unknown sender). key_file (default WAKESTEER_KEY_FILE): the run's key; every process
and the evaluation's client sign and verify with it (wakesteer.bus.signing); `signed` says whether.
"""
from __future__ import annotations

import os
import time
from typing import Callable, Optional, Sequence

from wakesteer.common.angles import wrap180_deg

from wakesteer.bus.protocol import flag_names, scenario_spec_field
from wakesteer.bus.simbus import SimBus, private_lcm_url

DT_S = 5.0
FAILURE_KINDS = ("anemometer-stuck", "anemometer-noisy", "anemometer-garbage", "vane-bias", "yaw-stuck",
                 "yaw-slow", "trip", "silent")
CONTROLLERS = ("greedy", "fixed", "mpc-ideal", "mpc-measured", "mpc-adaptive", "mpc-policy", "rl-policy", "lut",
               "lut-adaptive")
MPC_CONTROLLERS = ("mpc-ideal", "mpc-measured", "mpc-adaptive", "mpc-policy")  # they report estimate_abs_error
SOLVE_BUDGET_MS_MIN, SOLVE_BUDGET_MS_MAX = 0.01, 1e7  # the controller's --solve-budget-ms range


class FarmError(ValueError):
    """A farm the processes would refuse: `flag` "layout" or "turbine", `reason` libwake's words."""

    def __init__(self, flag: str, reason: str):
        super().__init__(f"--{flag}: {reason}")
        self.flag, self.reason = flag, reason


PAPER_ROW_TURBINES = 3  # libwake's row3: the paper's row of DTU 10 MW at 5 D


def farm_turbines(layout: str = "", turbine: str = "") -> int:
    """The turbine count of a farm as the processes' --layout / --turbine take it ("": row3,
    dtu10mw), checked as they check it (libwake's lw_layout_from_spec, 1 .. 128 turbines), so that
    a bad one is refused before any process starts. FarmError names the flag and the reason."""
    if (layout or "row3") == "row3" and (turbine or "dtu10mw") == "dtu10mw":
        return PAPER_ROW_TURBINES  # the default needs no libwake (a controller built alone has none)
    from wakesteer.libwake import LibwakeError
    from wakesteer.libwake import layout as libwake_layout
    try:
        x_m, _ = libwake_layout(layout or "row3", turbine=turbine or "dtu10mw")
    except LibwakeError as e:  # "layout: <reason> (status N)" or "turbine: ..."
        flag, _, reason = str(e).partition(": ")
        raise FarmError(flag, reason.rsplit(" (status ", 1)[0]) from None
    return len(x_m)


def add_farm_arguments(parser, solve_budget: bool = True) -> None:
    """--layout and --turbine ("" by default: the paper's row of DTU 10 MW), and --solve-budget-ms."""
    parser.add_argument("--layout", default="", help="the farm: row3 (the paper's, default), grid4x4, hornsrev1, "
                                                     "'x,y;x,y;...' [m] or a CSV of x_m,y_m")
    parser.add_argument("--turbine", default="", help="dtu10mw (default), v80, or PATH:D=<m>:hub=<m> (a CSV table)")
    if solve_budget:
        parser.add_argument("--solve-budget-ms", type=float, metavar="MS",
                            help="the controller's --solve-budget-ms: an MPC solve longer than this keeps the "
                                 "previous plan and counts as a deadline miss (its default 1000; Horns Rev 1's "
                                 "80 turbines need 10000)")


def farm_arguments_or_exit(parser, args) -> int:
    """The turbine count of add_farm_arguments' farm; a bad farm or budget is one line on stderr,
    exit 2, before any process starts."""
    budget_ms = getattr(args, "solve_budget_ms", None)
    if budget_ms is not None and not SOLVE_BUDGET_MS_MIN <= budget_ms <= SOLVE_BUDGET_MS_MAX:
        parser.exit(2, f"{parser.prog}: --solve-budget-ms {budget_ms:g}: not in [{SOLVE_BUDGET_MS_MIN:g}, "
                       f"{SOLVE_BUDGET_MS_MAX:.0f}]\n")
    try:
        return farm_turbines(args.layout, args.turbine)
    except FarmError as e:
        parser.exit(2, f"{parser.prog}: {e}\n")


# The controller's classical estimator and re-plan cadence, as its command line takes them:
# flag -> (controller flag, low, high, help). The ranges are the controller's (options.cpp).
ESTIMATOR_FLAGS = {
    "estimate_window": ("--estimate-window", 1.0, 3600.0,
                        "mpc-measured / lut: the vanes' and anemometers' means over S seconds (default 60)"),
    "estimate_ema": ("--estimate-ema", 0.01, 1.0,
                     "mpc-measured / lut: the estimate's EMA weight a decision (default 0.3, 'smooth'; 1: the "
                     "window mean alone, 'fast')"),
    "estimate_segment": ("--estimate-segment", 10.0, 3600.0,
                         "--estimate-filter adaptive: the longest segment [s] (default 600)"),
    "estimate_fast_window": ("--estimate-fast-window", 5.0, 1800.0,
                             "--estimate-filter adaptive: the change test's window [s] (default 40)"),
    "estimate_wd_change": ("--estimate-wd-change", 0.01, 90.0,
                           "--estimate-filter adaptive: a change of wd [deg] (default 3.5)"),
    "estimate_ws_change": ("--estimate-ws-change", 0.01, 30.0,
                           "--estimate-filter adaptive: a change of ws [m/s] (default 0.5)"),
    "estimate_wd_lead": ("--estimate-wd-lead", 0.0, 3600.0,
                         "--estimate-filter adaptive: a trending wd read this far ahead [s] (default 60)"),
    "mpc_period": ("--period", 5.0, 3600.0, "the MPC's re-plan period and the table's decision period [s] "
                                            "(default 60, the paper's)"),
}
ESTIMATE_WD_SOURCES = ("free-stream", "all")
ESTIMATE_FILTERS = ("ema", "adaptive")


def add_estimator_arguments(parser) -> None:
    """--estimate-window, --estimate-ema, --estimate-wd and --mpc-period (controller_settings_args)."""
    for key, (_, low, high, text) in ESTIMATOR_FLAGS.items():
        parser.add_argument("--" + key.replace("_", "-"), type=float, metavar="X", help=f"{text}; {low:g} .. {high:g}")
    parser.add_argument("--estimate-wd", choices=ESTIMATE_WD_SOURCES,
                        help="mpc-measured / lut: the wd from the free-stream vanes (default) or from all")
    parser.add_argument("--estimate-filter", choices=ESTIMATE_FILTERS,
                        help="mpc-measured / lut: window means and an EMA (ema, default) or the means since the "
                             "last detected change (adaptive; the controller's --help)")


def controller_settings_args(args, parser=None) -> list:
    """The controller's arguments for add_estimator_arguments' flags ([] for none given); a value
    out of range exits with one line (parser.exit) or raises ValueError."""
    out = []
    for key, (flag, low, high, _) in ESTIMATOR_FLAGS.items():
        v = getattr(args, key, None)
        if v is None:
            continue
        if not low <= v <= high:
            msg = f"--{key.replace('_', '-')} {v:g}: not in [{low:g}, {high:g}]"
            if parser is not None:
                parser.exit(2, f"{parser.prog}: {msg}\n")
            raise ValueError(msg)
        out += [flag, repr(float(v))]
    if getattr(args, "estimate_wd", None):
        out += ["--estimate-wd", args.estimate_wd]
    if getattr(args, "estimate_filter", None):
        out += ["--estimate-filter", args.estimate_filter]
    return out


def estimator_args_from_text(text: str) -> list:
    """The controller's arguments for a string of add_estimator_arguments' flags, e.g.
    "--estimate-filter adaptive --estimate-wd all" (a config's or an env's); ValueError naming what
    is wrong."""
    import argparse
    import shlex

    class _Parser(argparse.ArgumentParser):
        def error(self, message):
            raise ValueError(f"estimator settings {text!r}: {message}")

    parser = _Parser(prog="estimator settings", add_help=False)
    add_estimator_arguments(parser)
    return controller_settings_args(parser.parse_args(shlex.split(text or "")))


def solve_budget_args(budget_ms: Optional[float]) -> list:
    """The controller's arguments for a solve budget ([]: its default, 1000 ms)."""
    return [] if budget_ms is None else ["--solve-budget-ms", repr(float(budget_ms))]


def estimate_errors(solves) -> dict:
    """Mean |estimate - truth| of the MPC's inflow over solves [{"ws_mps", "wd_deg", "ti", "true": (ws, wd, ti)}]
    (as python/wakesteer/rl/farm.py's for SAC-MPC, the wd difference wrapped); None where no solve had its truth."""
    err = {"wd_deg": [], "ws_mps": [], "ti": []}
    for s in solves:
        if s.get("true") is None:
            continue
        ws, wd, ti = s["true"]
        err["ws_mps"].append(abs(s["ws_mps"] - ws))
        err["wd_deg"].append(abs(wrap180_deg(s["wd_deg"] - wd)))
        err["ti"].append(abs(s["ti"] - ti))
    return {k: (sum(v) / len(v) if v else None) for k, v in err.items()}


def run_cases(controller: str, wds_deg: Sequence[float], *, ws_mps: float = 10.0, ti: float = 0.07,
              seed: int = 1, burn_in_s: float = 300.0, duration_s: float = 1000.0,
              model: str = "niayifar-jimenez", policy: Optional[str] = None, yaw: Optional[str] = None,
              traces: bool = False, timeout_s: float = 600.0, url: Optional[str] = None,
              share_url: bool = False, attach: Optional[int] = None, lcm_log: Optional[str] = None,
              on_ready: Optional[Callable[[], None]] = None, tool: str = "wakesteer eval",
              failures: Sequence[dict] = (), controller_args: Sequence[str] = (),
              scenario: str = "", lut: Optional[str] = None, layout: str = "", turbine: str = "",
              field: Optional[int] = None, fields: Optional[Sequence[int]] = None,
              key_file: Optional[str] = None) -> dict:
    """Evaluate `controller` at each wind direction (one simulator env each, the same seed).
    field: the turbulence field of every case (None: the seed's own, field = seed). fields: one
    case per (field, wd), each with that field and seed = its field id (a test set: fields.py), all
    in one simulator process; `seed` and `field` are then unused.
    scenario: "" (constant inflow) or a spec in wakesteer-sim's --scenario syntax, the inflow of
    every case following it from its base (ws_mps, its wd, ti) and randomness (seed).
    layout, turbine: the farm ("" the paper's row of DTU 10 MW), as the processes' --layout /
    --turbine take them (a name such as grid4x4 / hornsrev1, 'x,y;...', a CSV; dtu10mw, v80,
    PATH:D=<m>:hub=<m>); both processes get the same, and a bad one is refused (farm_turbines)
    before either starts.
    on_ready is called once the simulator and the controller answer, before the first step (e.g.
    a barrier that makes experiments run at the same time).
    Raises SystemExit with one line on any failure (a process died, a refused reset, a timeout)."""
    if controller not in CONTROLLERS:
        raise SystemExit(f"{tool}: unknown controller {controller!r} (known: {', '.join(CONTROLLERS)})")
    if controller == "fixed" and not yaw:
        raise SystemExit(f"{tool}: --controller fixed needs --yaw")
    if not (0 < ws_mps <= 50 and 0 <= ti <= 0.5 and burn_in_s >= 0 and duration_s > 0 and wds_deg):
        raise SystemExit(f"{tool}: ws in (0, 50], ti in [0, 0.5], burn-in >= 0, duration > 0, >= 1 wd")
    for f in failures:
        if f.get("kind") not in FAILURE_KINDS or not isinstance(f.get("turbine"), int):
            raise SystemExit(f"{tool}: a failure needs a kind ({', '.join(FAILURE_KINDS)}) and a turbine index: {f}")
    try:
        farm_turbines(layout, turbine)
    except FarmError as e:
        raise SystemExit(f"{tool}: {e}") from None
    farm_args = [*(["--layout", layout] if layout else []), *(["--turbine", turbine] if turbine else [])]
    farm_named = {"layout": layout or "row3", "turbine": turbine or "dtu10mw"}
    try:
        spec_fields = {"scenario_spec": scenario} if scenario else {}
        if scenario:
            scenario_spec_field(scenario)
    except ValueError as e:
        raise SystemExit(f"{tool}: --scenario: {e}") from None
    if attach is not None:  # the caller chose the network (and started the processes)
        url = url if url is not None else os.environ.get("LCM_DEFAULT_URL", "")
        if not url.startswith("udpm://"):
            raise SystemExit(f"{tool}: --attach needs an LCM URL (LCM_DEFAULT_URL, udpm://...)")
    else:
        base_url = url
        try:  # our own port (and 4 MB socket buffers) within the caller's private namespace
            url = private_lcm_url(base_url, own_port=not share_url)
        except RuntimeError:
            raise SystemExit(f"{tool}: no private LCM URL (run it through tools/wakesteer, or set LCM_DEFAULT_URL with ttl=0)") from None
    from wakesteer_msgs import (channels, controller_status_t, farm_measurements_t, inflow_truth_t,
                                sim_control_t, sim_state_t)
    turbine_faults = flag_names(controller_status_t, "TFAULT_")  # {1: "ws_stuck", ...}
    fallbacks = flag_names(controller_status_t, "FALLBACK_")     # {1: "inflow_stale", ...}

    if fields is not None:
        fields = [int(f) for f in fields]
        if not fields or min(fields) < 0:
            raise SystemExit(f"{tool}: fields: one or more ids >= 0")
        case_of_env = [(f, f, float(w)) for f in fields for w in wds_deg]  # (seed, field, wd)
    else:
        if field is not None and int(field) < 0:
            raise SystemExit(f"{tool}: --field: an id >= 0")
        case_of_env = [(int(seed), None if field is None else int(field), float(w)) for w in wds_deg]
    wds = [c[2] for c in case_of_env]
    run_id = int(attach) if attach is not None else int.from_bytes(os.urandom(4), "little")
    n_steps = int(round((burn_in_s + duration_s) / DT_S))
    for attempt in range(3):  # a port another socket holds: the next one (our own port only)
        try:
            bus = SimBus(url, run_id, timeout_s, tool, key_file)
            break
        except RuntimeError as e:
            if attach is not None or share_url or attempt == 2:
                raise SystemExit(f"{tool}: {e}") from None
            url = private_lcm_url(base_url)
    meas = {i: [] for i in range(len(wds))}
    truth = {i: {} for i in range(len(wds))}
    status = {i: [] for i in range(len(wds))}
    solves = {i: [] for i in range(len(wds))}  # env -> [(episode, t_s, ws, wd, ti)] at each new solve
    solves_seen = {}  # env -> the n_solves of its last status
    with_truth = traces or controller in MPC_CONTROLLERS
    last_status = {}  # env -> the newest controller_status_t (its rejection counters)
    fault_seen = {i: {} for i in range(len(wds))}     # env -> {(turbine, fault name): first t_s}
    fallback_seen = {i: {} for i in range(len(wds))}  # env -> {fallback name: first t_s}

    def mine(h):  # the bus passes this run's well-formed messages only
        return h.env_id in meas

    def on_meas(m):
        if mine(m.header):
            meas[m.header.env_id].append(m)

    def on_truth(m):
        if mine(m.header):
            truth[m.header.env_id][round(m.header.t_s, 6)] = (m.ws_mps, m.wd_deg, m.ti)

    def on_status(m):
        if mine(m.header):
            e = m.header.env_id
            last_status[e] = m
            if traces:
                status[e].append(m)
            if m.n_solves > 0 and m.n_solves != solves_seen.get(e):
                solves[e].append((m.header.episode, m.header.t_s, m.mpc_ws_mps, m.mpc_wd_deg, m.mpc_ti))
            solves_seen[e] = m.n_solves
            if m.header.episode == bus.episodes.get(e):
                for bit, name in fallbacks.items():
                    if m.fallback_flags & bit:
                        fallback_seen[e].setdefault(name, m.header.t_s)
                for i in range(min(m.n_turbines, len(m.turbine_fault))):
                    for bit, name in turbine_faults.items():
                        if m.turbine_fault[i] & bit:
                            fault_seen[e].setdefault((i, name), m.header.t_s)

    bus.subscribe(channels.MEAS, farm_measurements_t, on_meas)
    bus.subscribe(channels.CTRL_STATUS, controller_status_t, on_status)
    if with_truth:
        bus.subscribe(channels.TRUTH, inflow_truth_t, on_truth)
    common = ["--envs", str(len(wds)), "--run-id", str(run_id)]
    ctrl_args = ["--mode", controller, "--start-after", repr(float(burn_in_s)), "--model", model, *controller_args]
    if yaw:
        ctrl_args += ["--yaw", yaw]
    if policy:
        ctrl_args += ["--policy", str(policy)]
    if lut:
        ctrl_args += ["--lut", str(lut)]
    t_wall = time.time()
    recorder = None
    try:
        if lcm_log:
            from wakesteer.bus.lcmlog import Recorder
            recorder = Recorder(lcm_log, bus.url, tool)
            recorder.start({"run_id": run_id, "controller_args": [*common, *ctrl_args], "tool": tool})
        if attach is None:
            bus.start_processes(len(wds), sim_args=farm_args, ctrl_args=[*ctrl_args, *farm_args])
        def reset(e: int, attempt: int) -> int:  # a new episode each try
            bus.episodes[e] = attempt + 1
            seed_e, field_e, _ = case_of_env[e]
            return bus.control(e, sim_control_t.CMD_RESET, seed=seed_e, field=field_e, scenario_id=0, ws_mps=float(ws_mps),
                               wd_deg=wds[e], ti=float(ti), duration_s=burn_in_s + duration_s, **spec_fields)
        bus.handshake(range(len(wds)), reset)  # reset until the controller is seen to answer
        for e in range(len(wds)):  # what came before the handshake's episode is not the run
            meas[e] = [m for m in meas[e] if m.header.episode == bus.episodes[e]]
            status[e] = [s for s in status[e] if s.header.episode == bus.episodes[e]]
            solves[e] = [s for s in solves[e] if s[0] == bus.episodes[e]]
        if failures:
            injected = [bus.control(e, sim_control_t.CMD_FAILURE, failure_turbine=int(f["turbine"]),
                                    failure_kind=getattr(sim_control_t, "FAILURE_" + f["kind"].upper().replace("-", "_")),
                                    failure_t_start_s=float(f.get("t_start_s", 0.0)),
                                    failure_duration_s=float(f.get("duration_s", 0.0)),
                                    failure_magnitude=float(f.get("magnitude", 0.0)))
                        for e in range(len(wds)) for f in failures]
            for r in bus.replies(injected):
                if r.state == sim_state_t.STATE_ERROR:
                    raise SystemExit(f"{tool}: the simulator refused a failure (error {r.error}; see its log)")
        if on_ready:
            on_ready()
        done = 0
        final = []
        while done < n_steps:  # all envs step together, 12 steps (one MPC period) a command
            k = min(12, n_steps - done)
            final = bus.replies([bus.control(e, sim_control_t.CMD_STEP, n_steps=k) for e in range(len(wds))])
            bad = [r for r in final if r.state not in (sim_state_t.STATE_READY, sim_state_t.STATE_DONE)]
            if bad:
                raise SystemExit(f"{tool}: step failed (error {bad[0].error})")
            done += k
        # the last statuses may trail the simulator's final reply
        bus.pump(lambda: all(e in last_status and last_status[e].header.t_s >= burn_in_s + duration_s - 1e-6
                             for e in range(len(wds))), wait_s=2.0)
        lates = [r.n_late_cmds for r in final]
    finally:
        try:
            bus.close()
        finally:
            if recorder:
                recorder.stop()
    cases, all_used = [], []
    for e, wd in enumerate(wds):
        ms = [m for m in meas[e] if m.header.t_s > burn_in_s + 1e-9]
        if not ms:
            raise SystemExit(f"{tool}: no measurements of case {e} arrived")
        n = ms[0].n_turbines
        turbine = [sum(m.power_w[i] for m in ms) / len(ms) for i in range(n)]
        yaws = [abs(m.yaw_offset_deg[i]) for m in ms for i in range(n)]
        # actuator duty: the nacelle's travel (heading, the short way round), a turbine's mean, per
        # hour of the evaluated stretch; following a turning wind counts as much as steering
        travel_deg = sum(abs(wrap180_deg(b.nacelle_heading_deg[i] - a.nacelle_heading_deg[i]))
                         for a, b in zip(ms, ms[1:]) for i in range(n))
        span_h = max(ms[-1].header.t_s - ms[0].header.t_s, 1e-9) / 3600.0
        seed_e, field_e, _ = case_of_env[e]
        case = {"wd_deg": wd, "seed": seed_e, "field": seed_e if field_e is None else field_e,
                "ws_mps": ws_mps, "ti": ti, "mean_farm_power_w": sum(turbine),
                "mean_turbine_power_w": turbine, "v30_pct": 100.0 * sum(y > 30.0 for y in yaws) / len(yaws),
                "yaw_deg_max_abs": max(yaws), "yaw_travel_deg_per_h": travel_deg / n / span_h,
                "deadline_misses": int(lates[e]), "samples": len(ms),
                # messages each process dropped (another run's, repeated, stale, failed checks)
                "turbine_faults": {f"{i}:{name}": t for (i, name), t in sorted(fault_seen[e].items())},
                "fallbacks": dict(sorted(fallback_seen[e].items())),
                "rejected": {"sim_cmds": int(final[e].n_rejected_cmds),
                             "ctrl_meas": int(last_status[e].n_rejected_meas) if e in last_status else None,
                             "ctrl_truth": int(last_status[e].n_rejected_truth) if e in last_status else None}}
        # one entry per solve after the burn-in: the inflow the MPC used from then on, and the truth
        used = [{"t_s": t, "ws_mps": ws_e, "wd_deg": wd_e, "ti": ti_e, "true": truth[e].get(round(t, 6))}
                for _, t, ws_e, wd_e, ti_e in solves[e] if t > burn_in_s - 1e-9]
        all_used += used
        if controller in MPC_CONTROLLERS:
            case["estimate_abs_error"] = estimate_errors(used)
        if traces:
            case["trace"] = {
                "t_s": [m.header.t_s for m in ms],
                "yaw_deg": [list(m.yaw_offset_deg[:n]) for m in ms],
                "power_w": [list(m.power_w[:n]) for m in ms],
                "ws_mps": [list(m.ws_mps[:n]) for m in ms],   # the anemometers and vanes: what an
                "wd_deg": [list(m.wd_deg[:n]) for m in ms],   # estimator from measurements sees
                "true_inflow": [truth[e].get(round(m.header.t_s, 6)) for m in ms],  # (ws, wd, TI)
            }
            case["mpc_inflow"] = used
        cases.append(case)
    extra = {}
    if controller in MPC_CONTROLLERS:
        extra["estimate_abs_error"] = estimate_errors(all_used)
    return {"controller": controller, "model": model, "seed": int(seed) if fields is None else None,
            "fields": sorted({c["field"] for c in cases}), "burn_in_s": burn_in_s, "run_id": run_id,
            "scenario": scenario or "constant", **farm_named,
            **extra,
            "lcm_retransmits": bus.n_retransmits, "lcm_bad_messages": bus.bad.as_dict(), "signed": bus.signing.signing,
            "duration_s": duration_s, "policy": str(policy) if policy else None,
            "wall_s": round(time.time() - t_wall, 2), "cases": cases}


def case_key(case: dict, with_field: bool = True) -> tuple:
    """A case's identity across controllers: its wind direction and turbulence field (results
    written before cases had fields: the direction alone)."""
    return round(case["wd_deg"], 6), case.get("field") if with_field else None


def gains_over(result: dict, baseline: dict) -> dict:
    """Power gain [%] of `result` over `baseline` (same cases, e.g. greedy): per wd (the summed
    power of its fields), per case (wd, field) and of the summed farm power (the paper's mean)."""
    with_field = all("field" in c for c in [*result["cases"], *baseline["cases"]])
    base = {case_key(c, with_field): c["mean_farm_power_w"] for c in baseline["cases"]}
    per_case, sums = {}, {}
    for c in result["cases"]:
        b = base.get(case_key(c, with_field))
        if b is None:
            raise ValueError(f"baseline has no case at wd {c['wd_deg']} field {c.get('field')}")
        per_case[f"{c['wd_deg']:g}/{c.get('field')}"] = 100.0 * (c["mean_farm_power_w"] / b - 1.0)
        p, q = sums.get(f"{c['wd_deg']:g}", (0.0, 0.0))
        sums[f"{c['wd_deg']:g}"] = (p + c["mean_farm_power_w"], q + b)
    per = {wd: 100.0 * (p / q - 1.0) for wd, (p, q) in sums.items()}
    total = sum(p for p, _ in sums.values())
    total_b = sum(q for _, q in sums.values())
    return {"per_wd_pct": per, "per_case_pct": per_case, "mean_pct": 100.0 * (total / total_b - 1.0)}
