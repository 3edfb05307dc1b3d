#!/usr/bin/env python3
"""bench wake: libwake's timings (from the C++ benchmark binary), and PyWake's in the same run when
PyWake is importable — in this interpreter, or in the one given by --pywake-python — with the ratios.

Prints one JSON line. PyWake is optional and never a dependency of the project: install it in a
scratch venv (pip install py_wake==2.6.20) and pass --pywake-python /path/to/venv/bin/python.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

# Timed in the PyWake interpreter: the same cases as bench_wake.cpp. Prints one JSON line.
PYWAKE_SCRIPT = r"""
import json, statistics, time, warnings
import numpy as np
warnings.filterwarnings("ignore")
import py_wake
from py_wake.deficit_models.gaussian import BastankhahGaussianDeficit
from py_wake.deflection_models.jimenez import JimenezWakeDeflection
from py_wake.examples.data.dtu10mw import DTU10MW
from py_wake.site import UniformSite
from py_wake.superposition_models import SquaredSum
from py_wake.wind_farm_models import PropagateDownwind

REPEATS = int(__import__("sys").argv[1])
wt = DTU10MW(); D = wt.diameter()
wfm = PropagateDownwind(UniformSite(ti=0.07), wt, wake_deficitModel=BastankhahGaussianDeficit(),
                        superpositionModel=SquaredSum(), deflectionModel=JimenezWakeDeflection(),
                        turbulenceModel=None)
x3, y3 = np.array([0, 5 * D, 10 * D]), np.zeros(3)
rng = np.random.default_rng(12345)
yaw = rng.uniform(-30, 30, size=(1000, 3)); yaw[:, 2] = 0

def median_s(fn, inner):
    samples = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for k in range(inner):
            fn(k)
        samples.append((time.perf_counter() - t0) / inner)
    return statistics.median(samples)

eval_s = median_s(lambda k: wfm(x3, y3, wd=270, ws=10, yaw=yaw[k], tilt=0).Power.values, 20)
ones = np.ones(1000)
batch_s = median_s(lambda k: wfm(x3, y3, wd=270 * ones, ws=10 * ones, yaw=yaw.T, tilt=0, time=True).Power.values, 2)
xg = np.array([(i % 10) * 5 * D for i in range(100)]); yg = np.array([(i // 10) * 5 * D for i in range(100)])
grid_s = median_s(lambda k: wfm(xg, yg, wd=270, ws=10, yaw=np.zeros(100), tilt=0).Power.values, 1)
yaw_g = rng.uniform(-30, 30, size=100)
grid_yawed_s = median_s(lambda k: wfm(xg, yg, wd=270, ws=10, yaw=yaw_g, tilt=0).Power.values, 1)
print(json.dumps({"py_wake_version": py_wake.__version__, "eval_3wt_us": eval_s * 1e6,
                  "batch1000_3wt_ms": batch_s * 1e3, "grid10x10_ms": grid_s * 1e3,
                  "grid10x10_yawed_ms": grid_yawed_s * 1e3,
                  "batch_method": "one time=True call with a 3 x 1000 yaw array"}))
"""


def run_pywake(python: str, repeats: int):
    probe = subprocess.run([python, "-c", "import py_wake"], capture_output=True)
    if probe.returncode != 0:
        return None
    proc = subprocess.run([python, "-c", PYWAKE_SCRIPT, str(repeats)], capture_output=True, text=True)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer bench wake", description=__doc__.split("\n\n")[0])
    ap.add_argument("--binary", required=True, help="path of wakesteer-bench-wake")
    ap.add_argument("--repeats", type=int, default=15, help="repeats per timing (median), default 15")
    ap.add_argument("--model", default="bastankhah-jimenez", help="libwake model (PyWake runs config A)")
    ap.add_argument("--pywake-python", default=sys.executable,
                    help="a Python interpreter with py_wake installed (default: this one)")
    args = ap.parse_args(argv)
    if not 1 <= args.repeats <= 10000:
        ap.error("--repeats must be in [1, 10000]")

    proc = subprocess.run([args.binary, "--model", args.model, "--repeats", str(args.repeats)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"wakesteer bench wake: {proc.stderr.strip()}", file=sys.stderr)
        return proc.returncode
    result = json.loads(proc.stdout)
    pywake = run_pywake(args.pywake_python, max(3, min(args.repeats, 7)))
    if pywake is None:
        result["pywake"] = "not installed (optional: --pywake-python PATH)"
    else:
        result["pywake"] = pywake
        if "error" not in pywake and args.model == "bastankhah-jimenez":
            result["speedup_vs_pywake"] = {
                key: round(pywake[key] / result[key], 1)
                for key in ("eval_3wt_us", "batch1000_3wt_ms", "grid10x10_ms", "grid10x10_yawed_ms")
            }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
