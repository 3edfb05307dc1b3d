"""The controller as aarch64 firmware under qemu-aarch64 (tools/wakesteer firmware, docs/firmware.md):
its C/C++ unit tests pass on the target; in the loop against the native simulator it gives the
native controller's commands (greedy bit for bit, the MPC within hil.py's stated bound); its
instruction counts per decision are deterministic, under the worst case put together from the
loop bounds, and an MPC mode's largest solve stays within the stated ratio of its median one.

Needs the cross build (build-aarch64/): `tools/wakesteer test` makes it when the cross toolchain is
installed, and with CI=true installs it (`tools/wakesteer firmware build`); elsewhere these skip."""
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import REPO_ROOT

FIRMWARE_DIR = pathlib.Path(os.environ.get("WAKESTEER_FIRMWARE_BUILD_DIR", REPO_ROOT / "build-aarch64")).resolve()
sys.path.insert(0, str(REPO_ROOT / "tools" / "firmware"))


def _firmware_hil():
    import firmware_hil
    return firmware_hil
# Under QEMU these take 100-600 s each (the MPC's dense grid checks, the 256-wide policy layers):
# `tools/wakesteer firmware test` runs them; the default test run runs the rest and covers the
# MPC on the target by the closed-loop comparison below.
SLOW_UNDER_QEMU = "^(ctrl_mpc|ctrl_mpc_alloc|test_policy|test_policy_builtin)$"


@pytest.fixture(scope="module")
def firmware():
    missing = [what for what, ok in (("qemu-aarch64", shutil.which("qemu-aarch64")),
                                     ("aarch64-linux-gnu-g++", shutil.which("aarch64-linux-gnu-g++")),
                                     (f"{FIRMWARE_DIR}/controller/process/wakesteer-controller",
                                      (FIRMWARE_DIR / "controller" / "process" / "wakesteer-controller").is_file()))
               if not ok]
    if missing:
        pytest.skip(f"the aarch64 cross build is absent ({', '.join(missing)}): `tools/wakesteer firmware build` "
                    "installs the cross toolchain and builds it (with CI=true `tools/wakesteer test` does)")
    os.environ["WAKESTEER_FIRMWARE_BUILD_DIR"] = str(FIRMWARE_DIR)
    return FIRMWARE_DIR


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def test_aarch64_unit_tests_pass_under_qemu(firmware):
    proc = subprocess.run(["ctest", "--test-dir", str(firmware), "--output-on-failure", "--no-tests=error",
                           "-j", "2", "-E", SLOW_UNDER_QEMU], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "100% tests passed" in proc.stdout
    # they ran on the target: every test binary is an aarch64 program
    exe = firmware / "tests" / "controller" / "test_ctrl_control"
    assert exe.read_bytes()[18:20] == (183).to_bytes(2, "little")  # ELF e_machine EM_AARCH64


def test_greedy_in_the_loop_is_bit_for_bit(firmware, tmp_path):
    _need_namespace()
    hil = _firmware_hil()
    r = hil.run_mode("greedy", [270.0], 100.0, 100.0, tmp_path, 300.0)
    assert r["bit_identical"], r
    assert r["in_the_loop"]["identical"] == r["in_the_loop"]["commands_native"] == 41  # reset + 40 steps
    assert r["replay_of_native_log"]["commands_identical"] == 41


def test_mpc_in_the_loop_is_bit_for_bit(firmware, tmp_path):
    """The MPC's search is the project's own DIRECT, built with -ffp-contract=off for both targets:
    the aarch64 controller's every command and status equal the native one's."""
    _need_namespace()
    hil = _firmware_hil()
    r = hil.run_mode("mpc-ideal", [265.0], 300.0, 300.0, tmp_path, 300.0)
    assert r["bit_identical"], r
    loop = r["in_the_loop"]
    assert loop["identical"] == loop["commands_native"] == loop["commands_aarch64"] == 121
    assert loop["max_abs_yaw_difference_deg"] == 0.0
    # every status (plan costs, flags, evaluations) is the native one's
    assert r["replay_of_native_log"]["statuses"] == r["replay_of_native_log"]["statuses_identical"] == 121


def test_instruction_counts_are_deterministic_bounded_and_even(firmware):
    _need_namespace()
    import timing
    from monitor_run import run_case
    runs = [run_case("mpc-ideal", "row3", 270.0, burn_in_s=timing.BURN_IN_S, duration_s=300.0, count_insns=True)
            for _ in range(2)]
    assert runs[0]["insns"]["decision"] == runs[1]["insns"]["decision"]  # the same count on every run
    d = timing.decisions(runs[0], 300.0)
    assert len(d["solve"]) == 6 and len(d["all"]) == 61
    solve = timing.stats(d["solve"])
    assert solve["max_over_median"] <= timing.SOLVE_MAX_OVER_MEDIAN_BOUND, solve
    worst = timing.worst_case(timing.units("row3", 8), max(d["other"]), with_policy=False)
    assert worst["decision"] >= max(d["all"]), (worst, solve)
    # the memory monitor ran too: painted stacks used, within what was painted
    for stack in runs[0]["stacks"]:
        assert 0 < stack["high_water_bytes"] < stack["painted_from_top_bytes"], stack
