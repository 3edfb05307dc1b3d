#!/usr/bin/env python3
"""The paper's benchmark with the shipped policy: greedy, the idealised MPC and SAC-MPC (the
controller running models/sac-mpc/policy.bin in C, mode mpc-policy) — and SAC-RL when
models/sac-rl/ exists — on the simulator (3 x DTU 10 MW, 5 D, 10 m/s, TI 7 %, wd 265/270/275,
300 s burn-in, 1000 s), all as LCM processes in lockstep. Prints the table (gain over greedy per
wind direction and mean, V30, max |yaw|) and writes results/demo/ (demo.json, yaw_270.png,
estimates.png). Runs inside an LCM namespace (tools/wakesteer demo makes one).

--layout L / --turbine T run greedy and the idealised MPC on another farm (--solve-budget-ms for
a large one: Horns Rev 1 needs 10000). A shipped policy runs only on the farm it was trained on
(models/<algo>/config.toml's [farm], by default the paper's row); on another it is left out with a
line saying why."""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from wakesteer.bus import signing

REPO = pathlib.Path(__file__).resolve().parents[3]

WDS = (265.0, 270.0, 275.0)


def figures(out: pathlib.Path, rows: dict) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    made = []
    n_shown = min(3, len(rows["greedy"]["cases"][0]["mean_turbine_power_w"]))  # the first turbines in layout order
    fig, axes = plt.subplots(1, n_shown, figsize=(4 * n_shown, 3.4), sharey=True, squeeze=False)
    axes = axes[0]
    for name, r in rows.items():
        c = next(c for c in r["cases"] if c["wd_deg"] == 270.0)
        t = np.asarray(c["trace"]["t_s"]) - r["burn_in_s"]
        yaw = np.asarray(c["trace"]["yaw_deg"])
        for i, ax in enumerate(axes):
            ax.plot(t, yaw[:, i], label=name)
            ax.set(title=f"turbine {i}", xlabel="time after burn-in [s]")
    axes[0].set_ylabel("yaw offset [deg]")
    axes[0].legend(fontsize=8)
    fig.suptitle("wd 270 deg: yaw trajectories")
    fig.tight_layout()
    fig.savefig(out / "yaw_270.png", dpi=110)
    plt.close(fig)
    made.append("yaw_270.png")
    if "SAC-MPC" in rows:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
        for c in rows["SAC-MPC"]["cases"]:
            s = [x for x in c["mpc_inflow"] if x["true"]]
            t = [x["t_s"] - rows["SAC-MPC"]["burn_in_s"] for x in s]
            for j, (key, k, lab) in enumerate((("wd_deg", 1, "wd [deg]"), ("ws_mps", 0, "ws [m/s]"), ("ti", 2, "TI [-]"))):
                ln, = axes[j].plot(t, [x[key] for x in s], "o-", ms=3, label=f"estimate, wd {c['wd_deg']:g}")
                axes[j].plot(t, [x["true"][k] for x in s], "--", color=ln.get_color())
                axes[j].set(xlabel="time after burn-in [s]", ylabel=lab)
        axes[0].legend(fontsize=7)
        fig.suptitle("SAC-MPC: the policy's inflow estimate (markers) and the true inflow (dashed)")
        fig.tight_layout()
        fig.savefig(out / "estimates.png", dpi=110)
        plt.close(fig)
        made.append("estimates.png")
    return made


def same_farm(a: tuple, b: tuple) -> bool:
    """Whether two (layout, turbine) specs are the same farm: positions and turbine table."""
    import numpy as np

    from wakesteer.libwake import layout, turbine_table
    (la, ta), (lb, tb) = a, b
    if not all(np.array_equal(u, v) for u, v in zip(layout(la, turbine=ta), layout(lb, turbine=tb))):
        return False
    x, y = turbine_table(ta), turbine_table(tb)
    return all(np.array_equal(x[k], y[k]) for k in x)


def policy_farm(model: str) -> tuple:
    """The (layout, turbine) a shipped policy was trained on: its config.toml's [farm]."""
    import tomllib

    from wakesteer.rl.farm import FARM_DEFAULTS
    cfg = REPO / "models" / model / "config.toml"
    f = tomllib.loads(cfg.read_text()).get("farm", {}) if cfg.is_file() else {}
    return (f.get("layout", FARM_DEFAULTS["farm"]["layout"]), f.get("turbine", FARM_DEFAULTS["farm"]["turbine"]))


def why_not_on(model: str, farm: tuple, n_turbines: int) -> str:
    """"" if the shipped policy models/<model>/ was trained on this farm, else the reason."""
    from wakesteer.envs import closed_loop
    trained = policy_farm(model)
    try:
        if same_farm(trained, farm):
            return ""
        n_trained = closed_loop.farm_turbines(*trained)
    except (RuntimeError, ValueError) as e:  # LibwakeError, FarmError: its farm is not readable here
        return f"its training farm {trained[0]} of {trained[1]} cannot be read ({e})"
    refused = ("the controller refuses a policy for another turbine count" if n_trained != n_turbines else
               "a policy holds only for the farm it was trained on")
    return (f"it was trained on {trained[0]} of {trained[1]} ({n_trained} turbines), this farm is {farm[0]} of "
            f"{farm[1]} ({n_turbines} turbines): {refused}")


def plan_of(farm: tuple, n_turbines: int) -> list:
    """(name, controller, policy file) to run: the baselines, then the shipped policies made for this farm."""
    plan = [("greedy", "greedy", None), ("idealised MPC", "mpc-ideal", None)]
    if same_farm(farm, ("row3", "dtu10mw")):  # the shipped table is the paper's row's
        plan.append(("lut-adaptive", "lut-adaptive", None))
    plan.append(("mpc-adaptive", "mpc-adaptive", None))
    for name, ctrl, model in (("SAC-MPC", "mpc-policy", "sac-mpc"), ("SAC-RL", "rl-policy", "sac-rl")):
        policy = REPO / "models" / model / "policy.bin"
        if not policy.is_file():
            if model == "sac-mpc":
                print(f"note: {policy.relative_to(REPO)} is missing: SAC-MPC left out", flush=True)
            continue
        why = why_not_on(model, farm, n_turbines)
        if why:
            print(f"note: {name} left out ({policy.relative_to(REPO)}): {why}", flush=True)
        else:
            plan.append((name, ctrl, policy))
    return plan


def print_table(rows: dict, paper_farm: bool) -> dict:
    """The gains over greedy per wd and mean, V30 and max |yaw| of each controller, printed."""
    from wakesteer.envs import closed_loop
    base = rows["greedy"]
    print()
    print(f"{'controller':<16}{'wd 265':>10}{'wd 270':>10}{'wd 275':>10}{'mean':>10}{'V30 %':>8}{'max|yaw|':>10}")
    table = {}
    for name, r in rows.items():
        g = closed_loop.gains_over(r, base)
        v30 = sum(c["v30_pct"] for c in r["cases"]) / len(r["cases"])
        ymax = max(c["yaw_deg_max_abs"] for c in r["cases"])
        table[name] = {"gain_pct": g["per_wd_pct"], "gain_mean_pct": g["mean_pct"], "v30_pct": v30,
                       "yaw_deg_max_abs": ymax, "policy": r.get("policy")}
        print(f"{name:<16}" + "".join(f"{v:>+9.1f}%" for v in g["per_wd_pct"].values()) +
              f"{g['mean_pct']:>+9.1f}%{v30:>8.1f}{ymax:>10.1f}")
    print("gain: farm power over greedy, mean over 1000 s after a 300 s burn-in, same simulator seed" +
          (" (paper: SAC-MPC +23 %, idealised MPC +22.2 %)" if paper_farm else ""))
    return table


def main(argv=None) -> int:
    from wakesteer.envs import closed_loop
    ap = argparse.ArgumentParser(prog="wakesteer demo", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(REPO / "results" / "demo"), help="output folder (default results/demo)")
    closed_loop.add_farm_arguments(ap)
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    n_turbines = closed_loop.farm_arguments_or_exit(ap, a)
    farm = (a.layout or "row3", a.turbine or "dtu10mw")
    paper_farm = same_farm(farm, ("row3", "dtu10mw"))
    if not paper_farm:
        print(f"farm: {farm[0]}, {n_turbines} x {farm[1]}", flush=True)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_of(farm, n_turbines)
    rows = {}
    t0 = time.time()
    for k, (name, ctrl, policy) in enumerate(plan):
        print(f"[{k + 1}/{len(plan)}] {name:<14} ({ctrl}{', ' + str(policy.relative_to(REPO)) if policy else ''}) ...",
              end="", flush=True)
        rows[name] = closed_loop.run_cases(ctrl, WDS, policy=str(policy) if policy else None, traces=True,
                                           tool="wakesteer demo", layout=a.layout, turbine=a.turbine,
                                           controller_args=closed_loop.solve_budget_args(a.solve_budget_ms))
        print(f" {rows[name]['wall_s']:.1f} s", flush=True)
    table = print_table(rows, paper_farm)
    made = figures(out, rows)
    (out / "demo.json").write_text(json.dumps({"layout": farm[0], "turbine": farm[1], "n_turbines": n_turbines,
                                               "table": table, "runs": {k: {kk: vv for kk, vv in v.items() if kk != "cases"}
                                                                        for k, v in rows.items()},
                                               "wall_s": round(time.time() - t0, 1)}, indent=1) + "\n")
    print(f"written: {out}/demo.json, " + ", ".join(made) + f"  ({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
