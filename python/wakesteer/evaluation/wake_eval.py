#!/usr/bin/env python3
"""wake-eval: evaluate farms with libwake, one JSON line in, one JSON line out.

Input line:  {"x_m": [...], "y_m": [...], "ws_mps": 10, "wd_deg": 270, "ti": 0.07,
              "yaw_deg": [...], "model": "bastankhah-jimenez", "turbine": "v80"}
             (yaw_deg defaults to zeros, model to niayifar-jimenez, the MPC's default, turbine to
             dtu10mw; a turbine is a name, dtu10mw or v80, or a CSV table ws_mps,power_w,ct with its
             rotor diameter and hub height in metres: "PATH:D=80:hub=70")
Output line: {"power_w": [...], "ws_eff_mps": [...], "ct": [...], "ti_eff": [...]}
             ws_eff_mps is PyWake's WS_eff: the effective hub wind speed before the cos(yaw) projection.
A bad line gets {"error": "..."} on its own output line and the next line is read; a key not named
above is an error too, and so is a layout with two turbines closer than one rotor diameter (or at
the same position), a turbine file that cannot be read (the error names its file and line).
"""
from __future__ import annotations

import argparse
import json
import math
import sys

MAX_TURBINES = 1024
DEFAULT_MODEL = "niayifar-jimenez"
DEFAULT_TURBINE = "dtu10mw"
INPUT_KEYS = ("x_m", "y_m", "ws_mps", "wd_deg", "ti", "yaw_deg", "model", "turbine")
MAX_CACHED_MODELS = 16  # (model, turbine) contexts kept; a stream of distinct CSV paths stays bounded


class BadInput(ValueError):
    pass


def _number(obj: dict, key: str, low: float = -math.inf, high: float = math.inf) -> float:
    if key not in obj:
        raise BadInput(f"missing field '{key}'")
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise BadInput(f"'{key}' must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise BadInput(f"'{key}' is not finite")
    if not (low <= v <= high):
        raise BadInput(f"'{key}' = {v} is outside [{low}, {high}]")
    return v


def _numbers(obj: dict, key: str, required: bool = True) -> list | None:
    if key not in obj:
        if required:
            raise BadInput(f"missing field '{key}'")
        return None
    v = obj[key]
    if not isinstance(v, list):
        raise BadInput(f"'{key}' must be a list of numbers")
    out = []
    for k, item in enumerate(v):
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise BadInput(f"'{key}'[{k}] must be a number")
        item = float(item)
        if not math.isfinite(item):
            raise BadInput(f"'{key}'[{k}] is not finite")
        out.append(item)
    return out


def parse_case(line: str, known_models: list) -> dict:
    try:
        obj = json.loads(line, parse_constant=lambda c: (_ for _ in ()).throw(BadInput(f"'{c}' is not allowed")))
    except BadInput:
        raise
    except (json.JSONDecodeError, RecursionError) as e:
        raise BadInput(f"not JSON: {e}") from None
    if not isinstance(obj, dict):
        raise BadInput("a line must be a JSON object")
    unknown = [key for key in obj if key not in INPUT_KEYS]
    if unknown:
        raise BadInput(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
                       f"(known: {', '.join(INPUT_KEYS)})")
    x = _numbers(obj, "x_m")
    y = _numbers(obj, "y_m")
    if len(x) != len(y):
        raise BadInput(f"x_m has {len(x)} values but y_m has {len(y)}")
    if len(x) == 0:
        raise BadInput("the farm has no turbines")
    if len(x) > MAX_TURBINES:
        raise BadInput(f"{len(x)} turbines is more than the maximum of {MAX_TURBINES}")
    yaw = _numbers(obj, "yaw_deg", required=False)
    if yaw is None:
        yaw = [0.0] * len(x)
    if len(yaw) != len(x):
        raise BadInput(f"yaw_deg has {len(yaw)} values for {len(x)} turbines")
    if any(abs(v) > 360.0 for v in yaw):
        raise BadInput("yaw_deg values must lie within +/-360")
    model = obj.get("model", DEFAULT_MODEL)
    if not isinstance(model, str) or model not in known_models:
        raise BadInput(f"unknown model {model!r} (known: {', '.join(known_models)})")
    turbine = obj.get("turbine", DEFAULT_TURBINE)
    if not isinstance(turbine, str) or not turbine:
        raise BadInput("'turbine' must be a name or a CSV path PATH:D=<m>:hub=<m>")
    return {
        "x_m": x, "y_m": y, "yaw_deg": yaw, "model": model, "turbine": turbine,
        "ws_mps": _number(obj, "ws_mps", 0.0, 100.0),
        "wd_deg": _number(obj, "wd_deg", -3600.0, 3600.0),
        "ti": _number(obj, "ti", 0.0, 1.0),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="wakesteer wake-eval",
        description=__doc__.split("\n\n")[0] + f" At most {MAX_TURBINES} turbines a line.",
        epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(argv)

    from wakesteer.libwake import LibwakeError, WakeModel, model_names, validate_layout  # after --help
    known = model_names()
    models: dict = {}
    out = sys.stdout
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            case = parse_case(line, known)
            key = (case["model"], case["turbine"])
            wm = models.get(key)
            if wm is None:
                if len(models) >= MAX_CACHED_MODELS:
                    models.clear()
                wm = models[key] = WakeModel(case["model"], max_turbines=MAX_TURBINES, turbine=case["turbine"])
            validate_layout(case["x_m"], case["y_m"], wm.diameter_m, MAX_TURBINES)
            wm.set_layout(case["x_m"], case["y_m"])
            r = wm.evaluate(case["ws_mps"], case["wd_deg"], case["ti"], case["yaw_deg"])
            reply = {"power_w": r.power_w.tolist(), "ws_eff_mps": r.ws_eff_mps.tolist(),
                     "ct": r.ct.tolist(), "ti_eff": r.ti_eff.tolist()}
        except (BadInput, LibwakeError) as e:
            reply = {"error": str(e)}
        out.write(json.dumps(reply, allow_nan=False) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
