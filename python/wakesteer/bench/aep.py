#!/usr/bin/env python3
"""bench aep: Horns Rev 1's steady greedy AEP over its wind rose (80 V80, PyWake 2.6.20's Hornsrev1Site
at 1 deg x 1 m/s: 8280 bins), libwake against PyWake in the same run, for the two configurations
PyWake ships as presets (bastankhah-jimenez, niayifar-jimenez-crespo), with the ratio.

Timed on each side, from the model's construction to the AEP in GWh: libwake through
wakesteer.steady.aep (WakeModel.evaluate_batch over every bin); PyWake as a user calls it,
`PropagateDownwind(Hornsrev1Site(), V80(), ...)(x, y, wd=0..359, ws=3..25, yaw=0).aep().sum()`, in the
interpreter given by --pywake-python or $WAKESTEER_PYWAKE_PYTHON (a scratch venv with py_wake 2.6.20;
never a dependency; one PyWake process a model, imported before the clock starts). The two sides
take turns — a PyWake run, then --repeats libwake runs, --pywake-repeats times — so that both see
the same load on a shared machine. Figures: the median and the fastest wall time of each side and
the median CPU time (process time, every thread), and their ratios. libwake runs in --workers threads (the CPUs it may use, as `aep` does; --workers 1: one),
PyWake as it runs by itself. Without PyWake the line says so (`pywake: {"absent": ...}`) and gives libwake's
timings alone. Prints one JSON line (--json OUT writes it too) with the command, git revision, CPU
model, load average and date.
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


from wakesteer.evaluation import lut as lut_tool  # git revision, CPU model

REPO = pathlib.Path(__file__).resolve().parents[3]

MODELS = ("bastankhah-jimenez", "niayifar-jimenez-crespo")
PYWAKE_ENV = "WAKESTEER_PYWAKE_PYTHON"

# Run in the PyWake interpreter: argv[1] a JSON {"x", "y", "model", "fixtures_dir"}; one timed AEP for
# every line read on stdin, one JSON line out for each.
PYWAKE_SCRIPT = r"""
import json, sys, time, warnings
import numpy as np
warnings.filterwarnings("ignore")
spec = json.loads(sys.argv[1])
sys.path.insert(0, spec["fixtures_dir"])
import py_wake
from py_wake.examples.data.hornsrev1 import V80, Hornsrev1Site
from gen_pywake_fixtures import make_wfm
x, y = np.array(spec["x"]), np.array(spec["y"])
print(json.dumps({"py_wake_version": py_wake.__version__}), flush=True)
for _ in sys.stdin:
    t0, c0 = time.perf_counter(), time.process_time()
    wfm = make_wfm(spec["model"], 0.1, V80())
    wfm.site = Hornsrev1Site()
    aep = float(wfm(x, y, wd=np.arange(360.0), ws=np.arange(3.0, 26.0), yaw=0, tilt=0).aep().sum())
    print(json.dumps({"aep_gwh": aep, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}), flush=True)
"""


class PyWakeRunner:
    """A PyWake process for one model: run() times one AEP there."""

    def __init__(self, python: str, model: str):
        from wakesteer.libwake import layout
        x, y = layout("hornsrev1", turbine="v80")
        spec = {"x": [float(v) for v in x], "y": [float(v) for v in y], "model": model,
                "fixtures_dir": str(REPO / "tools" / "fixtures")}
        self.proc = subprocess.Popen([python, "-c", PYWAKE_SCRIPT, json.dumps(spec)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.version = self._line()["py_wake_version"]

    def _line(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            err = self.proc.stderr.read().strip().splitlines()
            raise RuntimeError(err[-1] if err else "PyWake process ended")
        return json.loads(line)

    def run(self) -> dict:
        self.proc.stdin.write("run\n")
        self.proc.stdin.flush()
        return self._line()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def pywake_available(python) -> str | None:
    """None when python has py_wake; else why not."""
    if not python:
        return f"no PyWake interpreter given (--pywake-python PATH or ${PYWAKE_ENV})"
    try:
        probe = subprocess.run([python, "-c", "import py_wake"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as e:
        return f"{python}: cannot run ({e})"
    return None if probe.returncode == 0 else f"{python}: py_wake is not importable there"


class LibwakeRunner:
    """Horns Rev 1's greedy AEP with libwake: run() times one, from the model's construction."""

    def __init__(self, model: str, workers: int):
        from wakesteer.libwake import layout, turbine_table
        from wakesteer.steady.windrose import load_wind_rose
        self.model, self.workers = model, workers
        self.rose = load_wind_rose("hornsrev1", turbine_ws_mps=turbine_table("v80")["ws_mps"])
        self.x, self.y = layout("hornsrev1", turbine="v80")

    def run(self) -> dict:
        from wakesteer.steady.aep import aep_gwh, farm_power_over_rose
        from wakesteer.libwake import WakeModel
        t0, c0 = time.perf_counter(), time.process_time()
        models = [WakeModel(self.model, max_turbines=self.x.size, turbine="v80") for _ in range(self.workers)]
        for m in models:
            m.set_layout(self.x, self.y)
        aep = aep_gwh(self.rose.freq, farm_power_over_rose(models, self.rose))
        return {"aep_gwh": aep, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def summary(samples) -> dict:
    walls, cpus = [r["wall_s"] for r in samples], [r["cpu_s"] for r in samples]
    return {"median_s": statistics.median(walls), "min_s": min(walls), "samples_s": walls,
            "cpu_median_s": statistics.median(cpus), "cpu_samples_s": cpus, "aep_gwh": samples[-1]["aep_gwh"]}


def bench_model(model: str, python, repeats: int, pywake_repeats: int, workers: int) -> tuple[dict, str | None]:
    """(the model's figures, PyWake's version or None)."""
    lw = LibwakeRunner(model, workers)
    lw_samples, pw_samples, version = [], [], None
    pw = PyWakeRunner(python, model) if python else None
    try:
        for _ in range(pywake_repeats if pw else 1):
            if pw:
                pw_samples.append(pw.run())
            lw_samples += [lw.run() for _ in range(repeats)]
        version = pw.version if pw else None
    finally:
        if pw:
            pw.close()
    out = {"libwake": summary(lw_samples)}
    if pw_samples:
        p, lw = summary(pw_samples), out["libwake"]
        out.update({"pywake": p, "ratio_median": p["median_s"] / lw["median_s"], "ratio_min": p["min_s"] / lw["min_s"],
                    "ratio_cpu_median": p["cpu_median_s"] / lw["cpu_median_s"],
                    "aep_rel_diff": abs(lw["aep_gwh"] / p["aep_gwh"] - 1.0)})
    return out, version


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="wakesteer bench aep", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", default=",".join(MODELS), help=f"libwake models, comma separated ({','.join(MODELS)})")
    ap.add_argument("--repeats", type=int, default=3, help="libwake runs after each PyWake run (default 3)")
    ap.add_argument("--pywake-repeats", type=int, default=3, help="PyWake runs a model (default 3)")
    ap.add_argument("--pywake-python", default=os.environ.get(PYWAKE_ENV),
                    help=f"a Python interpreter with py_wake 2.6.20 (default ${PYWAKE_ENV}; none: libwake alone)")
    ap.add_argument("--workers", type=int, default=None,
                    help="libwake's threads (default: the CPUs this process may use, at most 16; as `aep`)")
    ap.add_argument("--json", help="write the JSON line to this file too")
    a = ap.parse_args(argv)
    from wakesteer.steady.aep import default_workers
    workers = a.workers or default_workers()
    if not 1 <= workers <= 64:
        ap.error("--workers must be in [1, 64]")
    models = [m for m in a.models.split(",") if m]
    from wakesteer.libwake import model_names
    unknown = [m for m in models if m not in model_names()]
    if unknown or not models:
        ap.error(f"--models: unknown {unknown} (known: {', '.join(model_names())})")
    if not (1 <= a.repeats <= 1000 and 1 <= a.pywake_repeats <= 100):
        ap.error("--repeats in [1, 1000], --pywake-repeats in [1, 100]")
    absent = pywake_available(a.pywake_python)
    if absent:
        print(f"bench aep: PyWake absent ({absent}): libwake's timings alone, no ratio", file=sys.stderr)
    results, version = {}, None
    for m in models:
        try:
            results[m], version = bench_model(m, None if absent else a.pywake_python, a.repeats, a.pywake_repeats,
                                              workers)
        except RuntimeError as e:
            print(f"bench aep: PyWake failed ({e}): libwake's timings alone", file=sys.stderr)
            absent = f"PyWake failed: {e}"
            results[m], _ = bench_model(m, None, a.repeats, 1, workers)
    from wakesteer.common.jsonreport import emit
    emit({"benchmark": "aep", "case": "Horns Rev 1: 80 x V80, hornsrev1 rose (8280 bins), greedy AEP",
          "n_bins": 8280, "libwake_workers": workers, "models": results,
          "pywake": {"absent": absent} if absent else {"py_wake_version": version},
          "provenance": {"command": "tools/wakesteer bench aep " + " ".join(argv), "git_revision": lut_tool.git_revision(),
                         "cpu_model": lut_tool.cpu_model(), "cpus": os.cpu_count(), "load_average": os.getloadavg(),
                         "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}},
         a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
