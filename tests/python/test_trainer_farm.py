"""Farm training (wakesteer.rl.farm) and the reproduction (python/wakesteer/evaluation/reproduce.py), end to end on
the real simulator and controller processes, in miniature: 2 envs, short episodes, a few hundred
transitions — every part runs (training, periodic evaluation through the controller's C path
against greedy, checkpoints, V30, export, held-out evaluation, figures, resume)."""
import json
import pathlib
import struct
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO_ROOT

pytest.importorskip("torch")

from wakesteer.rl import config as config_mod  # noqa: E402
from wakesteer.rl import farm  # noqa: E402

TINY = ["run.num_envs=2", "farm.episode_s=600", "sac.learning_starts=40", "sac.batch_size=32",
        "sac.buffer_size=2000", "eval.duration_s=300", "sac.checkpoint_every=20", "sac.log_every=5"]


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _env(port):
    return dict(os.environ, LCM_DEFAULT_URL=f"udpm://239.255.76.67:{port}?ttl=0")


def test_config_errors_are_one_line():
    with pytest.raises(config_mod.ConfigError, match="the farm trains"):
        farm.load_config(None, ["run.env=pendulum"])
    with pytest.raises(config_mod.ConfigError, match="eval.wds_deg"):
        farm.load_config(None, ["eval.wds_deg=265,north"])
    with pytest.raises(config_mod.ConfigError, match="farm.scenario"):
        farm.load_config(None, ["farm.scenario=gusty"])
    with pytest.raises(config_mod.ConfigError, match="unknown key"):
        farm.load_config(None, ["farm.wind=3"])
    with pytest.raises(config_mod.ConfigError, match="farm.layout: cannot read 'row5'"):
        farm.load_config(None, ["farm.layout=row5"])
    with pytest.raises(config_mod.ConfigError, match="farm.turbine: unknown turbine 'v90'"):
        farm.load_config(None, ["farm.turbine=v90"])
    cfg = farm.load_config(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-rl.toml", [])
    assert cfg["run"]["env"] == "sac-rl" and cfg["run"]["num_envs"] == 30 and cfg["sac"]["eval_every"] == 25000


def test_rolling_v30_window():
    v = farm.RollingV30(window=3)
    step = lambda counts: {"v30_count": np.array(counts), "turbine_samples": np.array([36] * len(counts)),  # noqa
                           "_v30_count": np.ones(len(counts), bool)}
    assert v(step([0, 36]))["v30_rolling_pct"] == pytest.approx(50.0)
    r = v(step([36, 36]))  # window of 3 env steps: [36, 36, 36]
    assert r["v30_rolling_pct"] == pytest.approx(100.0) and r["v30_window_steps"] == 3
    # a finished env's step arrives in final_info (SAME_STEP autoreset); its own slot is masked out
    info = {"v30_count": np.array([0, 0]), "turbine_samples": np.array([36, 36]), "_v30_count": np.array([True, False]),
            "final_info": {"v30_count": np.array([0, 0]), "turbine_samples": np.array([36, 36]),
                           "_v30_count": np.array([False, True])}}
    assert v(info)["v30_rolling_pct"] == pytest.approx(100.0 / 3)


def test_farm_training_evaluates_against_greedy_and_resumes(tmp_path):
    _need_namespace()
    cmd = [sys.executable, "-m", "wakesteer.rl.farm", "--config", str(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml"),
           "--no-progress", "--set", f"run.runs_dir={tmp_path}", "--set", "run.name=tiny", "--set", "run.total_steps=120",
           "--set", "sac.eval_every=60", *sum((["--set", s] for s in TINY), [])]
    env = dict(_env(7921))
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["env_steps"] == 120 and summary["updates"] > 0
    assert set(summary["lcm_losses"]) == {"n_step_resumes", "n_dropped_meas", "n_retransmits"}  # counted, normally 0
    d = tmp_path / "tiny"
    recs = [json.loads(x) for x in (d / "log.jsonl").read_text().splitlines()]
    evals = [x for x in recs if x["type"] == "eval_detail"]
    assert [x["env_steps"] for x in evals] == [0, 60, 120]      # at the start and every 60 transitions
    for x in evals:
        assert set(x["gain_pct"]) == {"265", "270", "275"} and x["controller"] == "mpc-policy"
        assert all(len(v) == 3 for v in x["turbine_power_w"].values())
        assert x["estimate_abs_error"]["wd_deg"] is not None and x["deadline_misses"] == 0
    base = [x for x in recs if x["type"] == "baseline"]
    assert base and base[0]["controller"] == "mpc-ideal" and base[0]["gain_mean_pct"] > 5  # idealised MPC (+9.9 % on validation field 500)
    assert any("v30_rolling_pct" in x for x in recs if x["type"] == "train")
    ev = json.loads((d / "eval" / "eval_000000120.json").read_text())
    case = ev["result"]["cases"][1]
    assert len(case["trace"]["t_s"]) == 60 and [s["t_s"] for s in case["mpc_inflow"]] == [300.0 + 60 * k for k in range(6)]
    assert (d / "eval" / "greedy.json").is_file() and list((d / "checkpoints").glob("ckpt_*.pt"))
    # Longer: resumes from the newest checkpoint (the baselines come from the cache)
    r2 = subprocess.run([*cmd, "--set", "run.total_steps=160"], capture_output=True, text=True, env=env, timeout=600)
    assert r2.returncode == 0, r2.stderr[-3000:]
    s2 = json.loads(r2.stdout.strip().splitlines()[-1])
    assert s2["env_steps"] == 160 and s2["resumed_from"].endswith("ckpt_000000000120.pt")


MINI_FARM = ["--layout", "0,0;400,0;800,0", "--turbine", "v80"]  # the paper's row of V80s (5 D), given by hand


def test_reproduce_in_miniature(tmp_path):
    """The reproduction on a farm of its --layout / --turbine (three V80s 5 D apart): the trainings'
    configs, every evaluation and the results carry it; the same --run for another farm is refused."""
    _need_namespace()
    base_args = [sys.executable, "-m", "wakesteer.evaluation.reproduce", "--results-dir", str(tmp_path),
                 "--run", "mini", "--steps", "80", "--seeds", "1", "--no-progress", "--set", "sac.eval_every=40",
                 *sum((["--set", s] for s in TINY), [])]
    args = [*base_args, *MINI_FARM]
    # The first time both trainings at once, each in its own process (--parallel); the second in-process
    r = subprocess.run([*args, "--parallel", "2"], capture_output=True, text=True, env=_env(7922), timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    root = tmp_path / "mini"
    assert r.stdout.count("in its own process") == 2 and (root / "runs" / "sac-rl-s1.out").is_file()
    res = json.loads((root / "results.json").read_text())
    assert set(res["algos"]) == {"sac-mpc", "sac-rl"}
    assert (res["layout"], res["turbine"]) == ("0,0;400,0;800,0", "v80")
    for algo in ("sac-mpc", "sac-rl"):
        f = farm.load_config(root / "runs" / f"{algo}-s1" / "config.toml")["farm"]
        assert (f["layout"], f["turbine"]) == ("0,0;400,0;800,0", "v80")
    for b in (root / "baselines").glob("*.json"):
        r = json.loads(b.read_text())
        assert (r["layout"], r["turbine"]) == ("0,0;400,0;800,0", "v80") and len(r["cases"][0]["mean_turbine_power_w"]) == 3
        assert max(c["mean_farm_power_w"] for c in r["cases"]) < 3 * 2.0e6  # V80s: 2 MW each at most
    assert res["baselines"]["mpc-ideal"]["gain_mean_pct"] > 10
    for algo, a in res["algos"].items():
        seed = a["per_seed"]["1"]
        assert seed["env_steps"] == 80 and set(seed["paper_cases"]["gain_pct"]) == {"265", "270", "275"}
        assert set(seed["held_out"]) == {"seed2", "seed3"}
        assert set(seed["held_out"]["seed2"]["gain_pct"]) == {"262", "268", "272", "278"}
        assert (root / "final" / f"{algo}-s1" / "policy" / "policy.bin").is_file()
    for f in ("power_comp.png", "yaw_270.png", "estimates.png", "flow.png", "v30.png"):
        assert (root / f).stat().st_size > 10_000, f
    # Again: everything is done, so nothing is retrained; this time the evaluated policy is the one
    # of the kept evaluations at 40 and 80 steps that gains most on validation field 501 (selection.py)
    # ... and it publishes into a docs folder: results.json, the figures, the block of results/reproduction.md
    docs = tmp_path / "docs"
    (docs / "results").mkdir(parents=True)
    (docs / "results" / "reproduction.md").write_text("# Results\n\nbefore\n<!-- reproduce: generated from results.json, do not edit -->\n"
                                     "old numbers\n<!-- reproduce: end -->\nafter\n")
    r2 = subprocess.run([*args, "--select-seeds", "501", "--publish", str(docs)], capture_output=True, text=True,
                        env=_env(7923), timeout=900)
    assert r2.returncode == 0 and r2.stdout.count("skipped") == 2, r2.stdout[-2000:]
    published = docs / "results" / "reproduction" / "results.json"
    assert json.loads(published.read_text()) == json.loads((root / "results.json").read_text())
    text = (docs / "results" / "reproduction.md").read_text()
    assert "old numbers" not in text and text.startswith("# Results\n\nbefore\n") and text.endswith("after\n")
    assert "| idealised MPC |" in text and "(the policy of step" in text
    assert all((docs / "figures" / "results" / f).stat().st_size > 10_000 for f in ("power_comp.png", "v30.png"))
    nodocs = subprocess.run([*args, "--skip-train", "--publish", str(tmp_path / "nowhere")], capture_output=True,
                            text=True, env=_env(7924), timeout=60)
    assert nodocs.returncode == 2 and "no generated block" in nodocs.stderr, nodocs.stderr[-2000:]  # before any work
    for algo, a in json.loads((root / "results.json").read_text())["algos"].items():
        sel = a["per_seed"]["1"]["selected"]
        assert sel["validation_seeds"] == [501] and set(sel["candidates_gain_pct"]) == {"40", "80"}
        assert sel["env_steps"] in (40, 80) and a["per_seed"]["1"]["policy_env_steps"] == sel["env_steps"]
        assert sel["validation_gain_pct"] == max(sel["candidates_gain_pct"].values()) or \
            abs(sel["validation_gain_pct"] - max(sel["candidates_gain_pct"].values())) < 1e-3
        assert f"step {sel['env_steps']}" in a["per_seed"]["1"]["policy"]["label"]
    protocol_seed = subprocess.run([*args, "--select-seeds", "1,501"], capture_output=True, text=True, env=_env(7924), timeout=60)
    assert protocol_seed.returncode == 2 and "--select-seeds" in protocol_seed.stderr
    test_field = subprocess.run([*args, "--select-seeds", "501,11"], capture_output=True, text=True, env=_env(7924), timeout=60)
    assert test_field.returncode == 2 and "field 11 is a test field" in test_field.stderr
    bad = subprocess.run([*args, "--parallel", "0"], capture_output=True, text=True, env=_env(7924), timeout=60)
    assert bad.returncode == 2 and "--parallel 1 .. 8" in bad.stderr
    unshippable = subprocess.run([*args, "--algos", "sac-rl", "--ship", "sac-mpc"], capture_output=True, text=True,
                                 env=_env(7924), timeout=60)
    assert unshippable.returncode == 2 and "--ship sac-mpc: algorithms of --algos sac-rl only" in unshippable.stderr
    other = subprocess.run(base_args, capture_output=True, text=True, env=_env(7924), timeout=60)
    assert other.returncode != 0 and other.stderr.strip().splitlines() == [
        f"wakesteer reproduce: {root / 'runs' / 'sac-mpc-s1'} was trained on --layout 0,0;400,0;800,0 --turbine v80, "
        "not row3 / dtu10mw: give another --run"], other.stderr
    # Wall times computed over both invocations and every training's resumes
    res2 = json.loads((root / "results.json").read_text())
    assert res2["invocations"] == 2 and res2["wall_s_all_invocations"] >= res["wall_s"] + res2["wall_s"] - 0.2
    assert all(p["train_wall_s"] > 0 for a in res2["algos"].values() for p in a["per_seed"].values())
    md = (root / "results.md").read_text()
    assert f"{res2['wall_s_all_invocations'] / 3600:.1f} h for the whole reproduction over its 2 invocation(s)" in md
    assert "| idealised MPC |" in md and "SAC-MPC seed 1 (the policy of step" in md


@pytest.mark.parametrize("controller,model", [("mpc-policy", "sac-mpc"), ("rl-policy", "sac-rl")])
def test_shipped_policies_reproduce_their_evaluation(controller, model):
    """models/<algo>/ is what eval uses without --policy, and it gives the farm power its
    evaluation.json documents (wd 270, seed 1, 300 s burn-in, 1000 s), exactly."""
    _need_namespace()
    doc = json.loads((REPO_ROOT / "models" / model / "evaluation.json").read_text())
    env = dict(_env(7925))
    r = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", "--controller", controller, "--wd", "270"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["policy"].endswith(f"models/{model}/policy.bin")
    assert res["cases"][0]["mean_farm_power_w"] == pytest.approx(doc["paper_cases"]["farm_power_w"]["270"], rel=1e-12)


def test_relative_wd_action_trains_and_runs_in_the_controller(tmp_path):
    """farm.wd_action relative: the env sends the measured wd plus a correction of at
    most wd_relative_deg, and the exported policy (POLICY_TAG_MPC_ESTIMATE_DWD) makes the
    controller's C path do the same: every solve's wd lies within 2 deg + that of the truth (the
    vanes' 60 s means are within about 1 deg of it), also for the untrained policy."""
    _need_namespace()
    cmd = [sys.executable, "-m", "wakesteer.rl.farm", "--config", str(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml"),
           "--no-progress", "--set", f"run.runs_dir={tmp_path}", "--set", "run.name=rel", "--set", "run.total_steps=60",
           "--set", "sac.eval_every=60", "--set", "farm.inflow_action=estimate", "--set", "farm.wd_action=relative",
           "--set", "farm.wd_relative_deg=3",
           *sum((["--set", s] for s in TINY), [])]
    env = dict(_env(7926))
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("eval_000000000.json", "eval_000000060.json"):
        ev = json.loads((tmp_path / "rel" / "eval" / name).read_text())
        assert ev["result"]["policy"].endswith(name.replace("eval_", "policy_").replace(".json", ".bin"))
        for case in ev["result"]["cases"]:
            errs = [abs(s["wd_deg"] - s["true"][1]) for s in case["mpc_inflow"] if s["true"]]
            assert errs and max(errs) <= 3.0 + 2.0, (name, case["wd_deg"], max(errs))
    with pytest.raises(config_mod.ConfigError, match="wd_action"):
        farm.load_config(None, ["farm.wd_action=sideways"])


def test_correction_action_trains_and_runs_in_the_controller(tmp_path):
    """farm.inflow_action correction: the env sends (dwd, dws, dti), the controller
    (--estimate-correction) adds them to its classical estimate, and the exported policy
    (POLICY_TAG_MPC_CORRECTION) makes mpc-policy's C path do the same: every solve of the evals
    lies within the correction ranges of the classical estimate, itself within about 1.5 deg and
    1.5 m/s of the truth, also for the untrained policy."""
    _need_namespace()
    cmd = [sys.executable, "-m", "wakesteer.rl.farm", "--config", str(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml"),
           "--no-progress", "--set", f"run.runs_dir={tmp_path}", "--set", "run.name=corr", "--set", "run.total_steps=60",
           "--set", "sac.eval_every=60", "--set", "farm.inflow_action=correction", "--set", "farm.correction_ws_mps=2",
           *sum((["--set", s] for s in TINY), [])]
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(_env(7927)), timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    log = [json.loads(line) for line in (tmp_path / "corr" / "log.jsonl").read_text().splitlines()]
    assert log
    from wakesteer.rl import export
    for name in ("eval_000000000.json", "eval_000000060.json"):
        ev = json.loads((tmp_path / "corr" / "eval" / name).read_text())
        kept = pathlib.Path(ev["result"]["policy"])  # the evaluated policy, kept beside its evaluation
        assert kept.parent == tmp_path / "corr" / "eval" and kept.name == name.replace("eval_", "policy_").replace(".json", ".bin")
        assert export.TAG_MPC_CORRECTION.encode() in kept.read_bytes()[:400]
        assert (kept.parent / kept.name.replace("policy_", "actor_").replace(".bin", ".pt")).is_file()
        for case in ev["result"]["cases"]:
            sol = [s for s in case["mpc_inflow"] if s["true"]]
            assert sol
            assert max(abs(s["wd_deg"] - s["true"][1]) for s in sol) <= 3.0 + 1.5, (name, case["wd_deg"])
            assert max(abs(s["ws_mps"] - s["true"][0]) for s in sol) <= 2.0 + 1.5, (name, case["wd_deg"])
    from wakesteer.rl import sac
    cfg = farm.load_config(None, ["farm.inflow_action=correction"])
    actor = sac.Actor(9, 3, -np.ones(3), np.ones(3))
    farm.export_trained(actor, cfg, tmp_path / "x", c_source=False)
    head = (tmp_path / "x" / "policy.bin").read_bytes()[:400]
    assert export.TAG_MPC_CORRECTION.encode() in head and struct.unpack_from("<d", head, 72)[0] == -4.0  # ws_mps_min
    with pytest.raises(config_mod.ConfigError, match="inflow_action"):
        farm.load_config(None, ["farm.inflow_action=guess"])
    with pytest.raises(config_mod.ConfigError, match="correction range ws_mps"):
        farm.load_config(None, ["farm.correction_ws_mps=25"])
