#!/usr/bin/env python3
"""bench aep: Horns Rev 1's steady greedy AEP over its wind rose (80 V80, PyWake 2.6.20's Hornsrev1Site
at 1 deg x 1 m/s: 8280 bins), libwake against PyWake in the same run, for the two configurations
PyWake ships as presets (bastankhah-jimenez, niayifar-jimenez-crespo), with the ratio.

Timed on each side, from the model's construction to the AEP in GWh: libwake through
wakesteer.aep (WakeModel.evaluate_batch over every bin); PyWake as a user calls it,
`PropagateDownwind(Hornsrev1Site(), V80(), ...)(x, y, wd=0..359, ws=3..25).aep().sum()`, in the
interpreter given by --pywake-python or $WAKESTEER_PYWAKE_PYTHON (a scratch venv with py_wake 2.6.20;
never a dependency). Each figure is the median of --repeats runs. Without PyWake the line says so
(`pywake: {"absent": ...}`) and gives libwake's timings alone. Prints one JSON line (--json OUT
writes it too) with the command, git revision, CPU model and date.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "tools" / "experiments"))
import lut as lut_tool  # noqa: E402  (git revision, CPU model)

MODELS = ("bastankhah-jimenez", "niayifar-jimenez-crespo")
PYWAKE_ENV = "WAKESTEER_PYWAKE_PYTHON"

# Run in the PyWake interpreter: argv[1] a JSON {"x", "y", "models", "repeats", "fixtures_dir"}.
PYWAKE_SCRIPT = r"""
import json, statistics, sys, time, warnings
import numpy as np
warnings.filterwarnings("ignore")
spec = json.loads(sys.argv[1])
sys.path.insert(0, spec["fixtures_dir"])
import py_wake
from py_wake.examples.data.hornsrev1 import V80, Hornsrev1Site
from gen_pywake_fixtures import make_wfm
x, y = np.array(spec["x"]), np.array(spec["y"])
out = {"py_wake_version": py_wake.__version__, "models": {}}
for model in spec["models"]:
    samples, aep = [], None
    for _ in range(spec["repeats"]):
        t0 = time.perf_counter()
        wfm = make_wfm(model, 0.1, V80())
        wfm.site = Hornsrev1Site()
        aep = float(wfm(x, y, wd=np.arange(360.0), ws=np.arange(3.0, 26.0), yaw=0, tilt=0).aep().sum())
        samples.append(time.perf_counter() - t0)
    out["models"][model] = {"aep_gwh": aep, "wall_s": statistics.median(samples), "samples_s": samples}
print(json.dumps(out))
"""


def libwake_aep(model_name: str, repeats: int) -> dict:
    from wakesteer.aep import aep_gwh, farm_power_over_rose
    from wakesteer.libwake import WakeModel, layout, turbine_table
    from wakesteer.windrose import load_wind_rose
    rose = load_wind_rose("hornsrev1", turbine_ws_mps=turbine_table("v80")["ws_mps"])
    x, y = layout("hornsrev1", turbine="v80")
    samples, aep = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        model = WakeModel(model_name, max_turbines=x.size, turbine="v80")
        model.set_layout(x, y)
        aep = aep_gwh(rose.freq, farm_power_over_rose(model, rose))
        samples.append(time.perf_counter() - t0)
    return {"aep_gwh": aep, "wall_s": statistics.median(samples), "samples_s": samples, "n_bins": rose.n_bins}


def pywake_aep(python: str | None, models, repeats: int) -> dict:
    if not python:
        return {"absent": f"no PyWake interpreter given (--pywake-python PATH or ${PYWAKE_ENV})"}
    try:
        probe = subprocess.run([python, "-c", "import py_wake; print(py_wake.__version__)"], capture_output=True,
                               text=True, timeout=120)
    except OSError as e:
        return {"absent": f"{python}: cannot run ({e})"}
    if probe.returncode != 0:
        return {"absent": f"{python}: py_wake is not importable there"}
    from wakesteer.libwake import layout
    x, y = layout("hornsrev1", turbine="v80")
    spec = {"x": [float(v) for v in x], "y": [float(v) for v in y], "models": list(models), "repeats": repeats,
            "fixtures_dir": str(REPO / "tools" / "fixtures")}
    proc = subprocess.run([python, "-c", PYWAKE_SCRIPT, json.dumps(spec)], capture_output=True, text=True)
    if proc.returncode != 0:
        last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"
        return {"error": last}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="wakesteer bench aep", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", default=",".join(MODELS), help=f"libwake models, comma separated ({','.join(MODELS)})")
    ap.add_argument("--repeats", type=int, default=5, help="libwake runs a model (median; default 5)")
    ap.add_argument("--pywake-repeats", type=int, default=3, help="PyWake runs a model (median; default 3)")
    ap.add_argument("--pywake-python", default=os.environ.get(PYWAKE_ENV),
                    help=f"a Python interpreter with py_wake 2.6.20 (default ${PYWAKE_ENV}; none: libwake alone)")
    ap.add_argument("--json", help="write the JSON line to this file too")
    a = ap.parse_args(argv)
    models = [m for m in a.models.split(",") if m]
    from wakesteer.libwake import model_names
    unknown = [m for m in models if m not in model_names()]
    if unknown or not models:
        ap.error(f"--models: unknown {unknown} (known: {', '.join(model_names())})")
    if not (1 <= a.repeats <= 1000 and 1 <= a.pywake_repeats <= 100):
        ap.error("--repeats in [1, 1000], --pywake-repeats in [1, 100]")
    lw = {m: libwake_aep(m, a.repeats) for m in models}
    pw = pywake_aep(a.pywake_python, models, a.pywake_repeats)
    results = {}
    for m in models:
        r = {"libwake_s": lw[m]["wall_s"], "libwake_samples_s": lw[m]["samples_s"], "aep_gwh_libwake": lw[m]["aep_gwh"]}
        p = pw.get("models", {}).get(m)
        if p:
            r.update({"pywake_s": p["wall_s"], "pywake_samples_s": p["samples_s"], "aep_gwh_pywake": p["aep_gwh"],
                      "ratio_pywake_over_libwake": p["wall_s"] / lw[m]["wall_s"],
                      "aep_rel_diff": abs(lw[m]["aep_gwh"] / p["aep_gwh"] - 1.0)})
        results[m] = r
    if "models" not in pw:
        print(f"bench aep: PyWake absent ({pw.get('absent') or pw.get('error')}): libwake's timings alone, no ratio",
              file=sys.stderr)
    from wakesteer.jsonreport import emit
    emit({"benchmark": "aep", "case": "Horns Rev 1: 80 x V80, hornsrev1 rose (8280 bins), greedy AEP",
          "n_bins": next(iter(lw.values()))["n_bins"], "models": results,
          "pywake": {k: v for k, v in pw.items() if k != "models"},
          "provenance": {"command": "tools/wakesteer bench aep " + " ".join(argv), "git_revision": lut_tool.git_revision(),
                         "cpu_model": lut_tool.cpu_model(), "cpus": os.cpu_count(),
                         "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}},
         a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
