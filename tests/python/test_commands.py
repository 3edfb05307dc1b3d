"""The launcher's commands that had no test, run as a user runs them (tools/wakesteer ...), at the
smallest sizes their flags allow: estimate-sweep on a two-case grid, the demo's table (which must be
the README's, figure for figure), and every benchmark (one JSON line, every figure finite, the
docs/results/performance.md's deterministic figures where it gives some)."""
import json
import math
import os
import subprocess
import sys

import pytest

from conftest import REPO_ROOT

LAUNCHER = str(REPO_ROOT / "tools" / "wakesteer")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _need_private_url():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _launch(*args, timeout_s=300, env=None):
    return subprocess.run([LAUNCHER, *args], capture_output=True, text=True, timeout=timeout_s, env=env)


def _one_json_line(proc):
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stdout[-3000:]  # one JSON line and nothing else on stdout
    return json.loads(lines[0])


def _numbers(value, path="$"):
    """Every number in a JSON value, with where it is (bools are not numbers here)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from _numbers(v, f"{path}[{k}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path, value


def _assert_all_finite(report):
    figures = list(_numbers(report))
    assert figures, report
    bad = [(path, v) for path, v in figures if not math.isfinite(v)]
    assert not bad, bad


def _assert_positive(report, keys):
    for key in keys:
        assert isinstance(report[key], (int, float)) and report[key] > 0, (key, report[key])


# ------------------------------------------------------------------------------- benchmark

def test_benchmark_on_two_scenarios(tmp_path):
    """benchmark with the idealised MPC and the fast table on a wd ramp and a TI step, two test
    fields: one JSON line, greedy's gain 0 by construction, the MPC ahead of it with no V30, the
    greedy nacelles following the ramp's 20 deg, paired intervals with their verdicts, the markdown
    and a summary block rendered from it; a variant it does not know, a policy file that is not
    there, or fields outside the test set are one clear error before anything runs."""
    _need_private_url()
    md, summary = tmp_path / "b.md", tmp_path / "benchmark.md"
    summary.write_text("before\n<!-- benchmark: generated from docs/results/benchmark/benchmark.json by tools/wakesteer benchmark, "
                      "do not edit -->\nold\n<!-- benchmark: end -->\nafter\n")
    rep = _one_json_line(_launch("benchmark", "--variants", "mpc-ideal,lut-fast", "--scenarios", "wd-ramp,ti-step",
                                 "--fields", "2", "--no-progress", "--markdown", str(md), "--summary", str(summary)))
    _assert_all_finite({k: v for k, v in rep.items() if k != "provenance"})
    assert rep["variants"] == ["greedy", "mpc-ideal", "lut-fast"] and rep["protocol"]["test_fields"] == [100, 101]
    s = rep["scenarios"]
    assert s["wd-ramp"]["controllers"]["greedy"]["gain_pct"]["mean"] == 0.0
    assert 5.0 < s["wd-ramp"]["controllers"]["mpc-ideal"]["gain_pct"]["mean"] < 40.0
    assert 5.0 < s["ti-step"]["controllers"]["mpc-ideal"]["gain_pct"]["mean"] < 40.0
    assert s["ti-step"]["controllers"]["mpc-ideal"]["v30_pct"] == 0.0
    # greedy turns with the wind: 20 deg over the 1000 s (72 deg/h), measured from 5 s in
    assert s["wd-ramp"]["controllers"]["greedy"]["yaw_travel_deg_per_h"]["mean"] == pytest.approx(72.0, rel=0.02)
    p = s["wd-ramp"]["paired"]["mpc-ideal"]["vs_lut_fast"]
    assert p["n"] == 2 and p["verdict"] in ("ahead", "behind", "level")
    assert "| MPC, true inflow (idealised) |" in md.read_text()
    text = summary.read_text()
    assert text.startswith("before\n") and text.endswith("after\n") and "old" not in text and "| wd-ramp |" in text
    assert len(rep["provenance"]["git_revision"]) >= 40 and rep["provenance"]["cpu_model"]
    bad = _launch("benchmark", "--variants", "mpc-oracle", "--no-progress")
    assert bad.returncode != 0 and "mpc-oracle" in bad.stderr and not bad.stdout
    missing = _launch("benchmark", "--variants", "sac-mpc", "--sac-mpc-policy", str(tmp_path / "none.bin"),
                      "--no-progress")
    assert missing.returncode != 0 and "none.bin" in missing.stderr and not missing.stdout
    not_test = _launch("benchmark", "--first-field", "600", "--no-progress")
    assert not_test.returncode != 0 and "test ids" in not_test.stderr and not not_test.stdout
    not_validation = _launch("benchmark", "--validation", "--first-field", "100", "--no-progress")
    assert not_validation.returncode != 0 and "validation ids" in not_validation.stderr and not not_validation.stdout


def test_benchmark_on_validation_fields_pairs_a_policy_with_its_base():
    """--validation: the protocol on validation fields (design, selection), recorded as such; a
    policy's paired difference against the controller whose estimate it corrects (vs_base)."""
    _need_private_url()
    rep = _one_json_line(_launch("benchmark", "--validation", "--variants", "mpc-measured,sac-mpc",
                                 "--scenarios", "paper", "--fields", "2", "--no-progress"))
    assert rep["protocol"]["field_role"] == "validation" and rep["protocol"]["validation_fields"] == [500, 501]
    base = rep["scenarios"]["paper"]["paired"]["sac-mpc"]["vs_base"]
    assert base["n"] == 2 and base["verdict"] in ("ahead", "behind", "level")


# ------------------------------------------------------------------------------- estimate-sweep

def test_estimate_sweep_on_a_two_case_grid(tmp_path):
    """wd 270, the unbiased estimate and a +2 deg one, 60 s of control after the 300 s burn-in, and
    the estimate from the measured wd: the estimate is used (a bias changes the farm power), each
    figure is what the others say it is, and --json writes the printed line."""
    _need_private_url()
    out_json = tmp_path / "sweep.json"
    proc = _launch("estimate-sweep", "--wd", "270", "--dwd", "0,2", "--dws", "0", "--ti", "0.07",
                   "--duration", "60", "--measured", "--json", str(out_json), timeout_s=180)
    report = _one_json_line(proc)
    assert json.loads(out_json.read_text()) == report
    _assert_all_finite(report)
    assert report["benchmark"] == "estimate-sweep" and report["duration_s"] == 60.0
    unbiased, biased = report["cases"]
    assert (unbiased["dwd_deg"], biased["dwd_deg"]) == (0.0, 2.0)
    for case in (unbiased, biased):
        assert case["wd_deg"] == 270.0 and case["dws_mps"] == 0.0 and case["ti"] == 0.07
        assert 3e6 < case["farm_power_w"] < 3 * 10e6  # three DTU 10 MW at 10 m/s, in wakes
    assert unbiased["vs_unbiased_pct"] == 0.0
    assert biased["farm_power_w"] != unbiased["farm_power_w"]  # the MPC steered on the estimate given
    assert biased["vs_unbiased_pct"] == pytest.approx(100 * (biased["farm_power_w"] / unbiased["farm_power_w"] - 1),
                                                      rel=1e-12)
    best = max(report["cases"], key=lambda c: c["vs_unbiased_pct"])
    assert report["best_per_wd"] == {"270": best}
    assert report["best_constant_bias"]["vs_unbiased_pct"] == pytest.approx(best["vs_unbiased_pct"], rel=1e-12)
    (measured,) = report["measured_wd"]
    # The turbines' measured wd is the truth plus sensor noise: an estimate within a degree or so
    # steers the MPC almost as the unbiased one does over 60 s.
    assert 0 < measured["mean_abs_wd_error_deg"] < 2.0
    assert abs(measured["vs_unbiased_pct"]) < 0.5


def test_estimate_sweep_on_another_farm():
    """--layout / --turbine: two V80s 5 D apart, the unbiased estimate and a +2 deg one; the farm
    is in the report and its power is the V80s' (2 MW each at most)."""
    _need_private_url()
    report = _one_json_line(_launch("estimate-sweep", "--layout", "0,0;400,0", "--turbine", "v80", "--wd", "270",
                                    "--dwd", "0,2", "--dws", "0", "--ti", "0.07", "--duration", "60", timeout_s=180))
    assert (report["layout"], report["turbine"]) == ("0,0;400,0", "v80")
    unbiased, biased = report["cases"]
    assert 0.5e6 < unbiased["farm_power_w"] < 2 * 2.0e6 and biased["farm_power_w"] != unbiased["farm_power_w"]


def test_estimate_sweep_refuses_a_shared_url():
    proc = _launch("estimate-sweep", "--wd", "270", timeout_s=120,
                   env=dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7667?ttl=1"))
    assert proc.returncode == 2 and "no private LCM URL" in proc.stderr, proc.stderr[-2000:]


# ---------------------------------------------------------------------------------- demo table

def _readme_demo_table():
    """The table lines of the README's 'Measured here' block (header and one row a controller)."""
    lines = (REPO_ROOT / "README.md").read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("controller ") and "wd 265" in line)
    end = next(k for k in range(start, len(lines)) if lines[k].startswith("```"))
    return lines[start:end]


def test_demo_table_is_the_readmes(tmp_path):
    """python/wakesteer/evaluation/demo_table.py, the table of `tools/wakesteer demo` (lockstep, deterministic): the table
    printed is the README's, line for line; demo.json holds the same figures; the two figures are PNGs."""
    _need_private_url()
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.demo_table", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    readme_table = _readme_demo_table()
    assert [row.split()[0] for row in readme_table[1:]] == ["greedy", "idealised", "lut-adaptive", "mpc-adaptive",
                                                            "SAC-MPC", "SAC-RL"]
    printed = proc.stdout.splitlines()
    start = printed.index(readme_table[0])
    assert printed[start:start + len(readme_table)] == readme_table
    demo = json.loads((tmp_path / "demo.json").read_text())
    _assert_all_finite(demo["table"])
    assert list(demo["table"]) == ["greedy", "idealised MPC", "lut-adaptive", "mpc-adaptive", "SAC-MPC", "SAC-RL"]
    for row, (name, figures) in zip(readme_table[1:], demo["table"].items()):
        assert row.startswith(name)
        cells = row[len(name):].split()
        printed_gains = [float(c.rstrip("%")) for c in cells[:4]]
        gains = list(figures["gain_pct"].values()) + [figures["gain_mean_pct"]]
        assert gains == pytest.approx(printed_gains, abs=0.05 + 1e-9)
        assert figures["v30_pct"] == pytest.approx(float(cells[4]), abs=0.05 + 1e-9)
        assert figures["yaw_deg_max_abs"] == pytest.approx(float(cells[5]), abs=0.05 + 1e-9)
    assert demo["table"]["greedy"]["gain_mean_pct"] == 0.0
    for png in ("yaw_270.png", "estimates.png"):
        assert (tmp_path / png).read_bytes()[:8] == PNG_MAGIC, png


def test_demo_on_another_farm(tmp_path):
    """demo --layout / --turbine: greedy and the idealised MPC on two V80s 5 D apart; the shipped
    policies (the paper's row of DTU 10 MW) are left out with a line saying why; demo.json names the farm."""
    _need_private_url()
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.demo_table", "--out", str(tmp_path),
                           "--layout", "0,0;400,0", "--turbine", "v80"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    notes = [line for line in proc.stdout.splitlines() if line.startswith("note: ")]
    assert len(notes) == 2 and all("trained on row3 of dtu10mw (3 turbines), this farm is 0,0;400,0 of v80 (2 turbines): "
                                   "the controller refuses a policy for another turbine count" in n for n in notes), notes
    demo = json.loads((tmp_path / "demo.json").read_text())
    assert (demo["layout"], demo["turbine"], demo["n_turbines"]) == ("0,0;400,0", "v80", 2)
    assert list(demo["table"]) == ["greedy", "idealised MPC", "mpc-adaptive"]
    assert demo["table"]["idealised MPC"]["gain_mean_pct"] > 0
    assert "(paper:" not in proc.stdout
    assert (tmp_path / "yaw_270.png").read_bytes()[:8] == PNG_MAGIC


UNREADABLE = "(neither a layout name: row3, grid4x4, hornsrev1, nor 'x,y;x,y;...', nor a readable CSV file)"
BAD_FARMS = [  # (the command's script and arguments, the one error line)
    (["eval.py", "--controller", "greedy", "--layout", "row5"], f"wakesteer eval: --layout: cannot read 'row5' {UNREADABLE}"),
    (["demo_table.py", "--layout", "0,0;1"],
     "wakesteer demo: --layout: layout '0,0;1': turbine 1 '1': 1 value, expected 2 (x_m,y_m)"),
    (["estimate_sweep.py", "--layout", "/nonexistent/farm.csv"],
     f"wakesteer estimate-sweep: --layout: cannot read '/nonexistent/farm.csv' {UNREADABLE}"),
    (["reproduce.py", "--layout", "row5"], f"wakesteer reproduce: --layout: cannot read 'row5' {UNREADABLE}"),
    (["reproduce.py", "--turbine", "v90"], "wakesteer reproduce: --turbine: unknown turbine 'v90' (a turbine is a name "
                                           "(dtu10mw, v80) or a CSV table with its rotor diameter and hub height, "
                                           "PATH:D=<m>:hub=<m>)"),
]


@pytest.mark.parametrize("args,says", BAD_FARMS, ids=[" ".join(a) for a, _ in BAD_FARMS])
def test_a_bad_farm_is_one_line_before_any_process(tmp_path, args, says):
    """Each command that takes a farm refuses an unknown layout name, a malformed layout, a missing
    CSV or an unknown turbine with one line naming the flag and the problem, exit 2, before it
    starts a process or writes a result."""
    _need_private_url()
    out = ["--results-dir", str(tmp_path / "out")] if args[0] == "reproduce.py" else \
        ["--out", str(tmp_path / "out")] if args[0] == "demo_table.py" else []
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation." + args[0].removesuffix(".py"), *args[1:], *out],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [says], proc.stderr[-2000:]
    assert proc.stdout == "" and not (tmp_path / "out").exists()


def test_demo_launcher_passes_the_farm():
    """tools/wakesteer demo takes --layout / --turbine / --solve-budget-ms (and refuses others);
    a bad farm is the demo's one error line and exit 2."""
    _need_private_url()
    proc = _launch("demo", "--turbine", "v90", timeout_s=120)
    errors = [line for line in proc.stderr.splitlines() if line.startswith("wakesteer")]
    assert proc.returncode == 2 and errors == ["wakesteer demo: --turbine: unknown turbine 'v90' (a turbine is a name "
                                               "(dtu10mw, v80) or a CSV table with its rotor diameter and hub height, "
                                               "PATH:D=<m>:hub=<m>)"], proc.stderr
    assert "[1/" not in proc.stdout
    proc = _launch("demo", "--solve-budget-ms", timeout_s=60)
    assert proc.returncode == 2 and "demo: --solve-budget-ms needs a value" in proc.stderr


# -------------------------------------------------------------------------------------- bench

def test_bench_wake():
    report = _one_json_line(_launch("bench", "wake", "--repeats", "1"))
    _assert_all_finite(report)
    assert report["bench"] == "wake" and report["repeats"] == 1
    _assert_positive(report, ["eval_3wt_us", "eval_3wt_new_wd_us", "batch1000_3wt_ms", "grid10x10_ms",
                              "grid10x10_yawed_ms"])


def test_bench_sim():
    """--sim-seconds 10, the smallest allowed (the set-up and the 30-farm part are fixed: ~6 s of CPU).
    docs/results/performance.md: peak memory 948 MB for all of it in one process (30 farms on 16 training fields; measured 947.9 MB)."""
    report = _one_json_line(_launch("bench", "sim", "--sim-seconds", "10"))
    _assert_all_finite(report)
    assert report["bench"] == "sim" and report["threads"] == 1
    _assert_positive(report, ["rtf_3wt", "rtf_3wt_dt1", "rtf_16wt", "env_steps_per_s_30env", "setup_s"])
    assert report["peak_rss_mb"] == pytest.approx(948, rel=0.05)


def test_bench_mpc():
    """One solve of each size. docs/results/performance.md: 120 and 640 evaluations a solve (40 a turbine), the loop
    and the solves allocating nothing (loop_heap_allocs 0, heap_allocs_per_solve 0)."""
    report = _one_json_line(_launch("bench", "mpc", "--solves", "1", "1"))
    _assert_all_finite(report)
    assert report["bench"] == "mpc" and report["solves_3wt"] == 1 and report["solves_16wt"] == 1
    _assert_positive(report, ["solve_ms_median_3wt", "solve_ms_max_3wt", "solve_ms_median_16wt", "solve_ms_max_16wt"])
    assert report["evals_per_turbine"] == 40
    assert report["evals_per_solve_3wt"] == 3 * 40 and report["evals_per_solve_16wt"] == 16 * 40
    assert report["loop_steps"] > 0 and report["loop_heap_allocs"] == 0
    assert report["heap_allocs_per_solve_3wt"] == report["heap_allocs_per_solve_16wt"] == 0.0


def test_bench_mpc_farm():
    """bench mpc --layout L --turbine T: one JSON line for that farm over the wind rose; 40 evaluations
    a turbine; a bad farm is one clear error."""
    report = _one_json_line(_launch("bench", "mpc", "--layout", "grid4x4", "--turbine", "v80", "--solves", "2"))
    _assert_all_finite(report)
    assert (report["layout"], report["turbine"], report["n_turbines"], report["solves"]) == ("grid4x4", "v80", 16, 2)
    _assert_positive(report, ["solve_ms_median", "solve_ms_p99", "solve_ms_max", "cpu_ms_median", "cpu_ms_max"])
    assert report["solve_ms_median"] <= report["solve_ms_p99"] <= report["solve_ms_max"]
    assert report["evals_per_solve"] == 16 * 40
    proc = _launch("bench", "mpc", "--layout", "0,0;10,0")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().splitlines()[-1] == (
        "wakesteer-bench-mpc: --layout: layout '0,0;10,0': turbine 1 at (10, 0) is 10 m from turbine 0 at (0, 0), "
        "closer than one rotor diameter (178.3 m)")


def test_bench_mpc_budget_check():
    """--budget-check: each solve repeated with 10x the evaluations a turbine, J compared;
    on the paper's row the 40-evaluation plans are within 1 % of it. Without --layout: refused."""
    report = _one_json_line(_launch("bench", "mpc", "--layout", "row3", "--solves", "4", "--budget-check"))
    _assert_all_finite(report)
    assert report["budget_check_factor"] == 10
    assert report["j_gap_pct_worst"] <= report["j_gap_pct_median"]
    assert -1.0 < report["j_gap_pct_worst"] and report["j_gap_pct_median"] < 1.0
    proc = _launch("bench", "mpc", "--budget-check")
    assert proc.returncode == 2 and "--budget-check needs --layout" in proc.stderr


def test_bench_train():
    """SAC-MPC on one env, one transition of random actions and one with updates, then its
    evaluation and baselines (the smallest run the flags allow, ~25 s)."""
    _need_private_url()
    report = _one_json_line(_launch("bench", "train", "--envs", "1", "--warmup", "1", "--learn", "1",
                                    "--modes", "sac-mpc", timeout_s=300))
    _assert_all_finite(report)
    assert report["benchmark"] == "train" and report["num_envs"] == 1
    _assert_positive(report, ["env_steps_per_s_sac_mpc", "env_steps_per_s_stepping_sac_mpc",
                              "projected_500k_s_sac_mpc", "updates_per_s_sac_mpc"])
    detail = report["detail_sac_mpc"]
    profile = detail["profile"]
    assert profile["steps_stepping"] == 1 and profile["steps_with_updates"] == 1
    assert detail["updates"] == profile["updates_per_step"] * profile["steps_with_updates"]
    assert set(detail["peak_rss_mb"]) == {"trainer", "sim", "controller"}
    assert all(v > 0 for v in detail["peak_rss_mb"].values())
    assert profile["eval_s_each"] > 0 and profile["baselines_s"] > 0


# ------------------------------------------------------------------------------- sim-figures

def test_sim_figures_of_another_farm(tmp_path):
    """sim-figures --layout: the flow picture of any farm (here 16 turbines under column-wise
    yaw); a --yaw of the wrong length is one clear error."""
    yaw = ",".join(["20", "15", "10", "0"] * 4)
    proc = _launch("sim-figures", "--layout", "grid4x4", "--wd", "270", "--yaw", yaw, "--out", str(tmp_path))
    rep = _one_json_line(proc)
    assert rep["n_turbines"] == 16 and rep["mean_farm_power_w"] > 1e7
    assert (tmp_path / "flow_grid4x4_wd270.png").read_bytes()[:8] == PNG_MAGIC
    bad = _launch("sim-figures", "--layout", "grid4x4", "--yaw", "1,2,3", "--out", str(tmp_path))
    assert bad.returncode != 0 and "3 values for 16 turbines" in bad.stderr
    bad = _launch("sim-figures", "--layout", "row5", "--out", str(tmp_path))
    assert bad.returncode != 0 and bad.stderr.strip().splitlines()[-1].startswith(
        "wakesteer sim-figures: layout: cannot read 'row5'"), bad.stderr
