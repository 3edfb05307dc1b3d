"""Python binding of libwake (ctypes; nothing to compile).

    from wakesteer.libwake import WakeModel      # installed as part of the wakesteer package
    wm = WakeModel("niayifar-jimenez")
    wm.set_layout([0, 891.5, 1783], [0, 0, 0])
    r = wm.evaluate(ws_mps=10, wd_deg=270, ti=0.07, yaw_deg=[20, 15, 0])
    r.power_w, r.ws_eff_mps, r.ct, r.ti_eff      # numpy arrays, one value per turbine

Turbines and layouts by name or specification, as the processes' --turbine and --layout take them
(libwake is the one place that knows them):

    WakeModel(turbine="v80")                       # or "dtu10mw" (default), or "my.csv:D=80:hub=70"
    x, y = layout("hornsrev1")                     # or "row3", "grid4x4" (in the turbine's diameters),
    x, y = layout("grid4x4", turbine="v80")        # "x,y;x,y;..." [m], a CSV file (x_m,y_m)
    turbine_names(), layout_names()

The shared library is the one wakesteer.common.paths names ($LIBWAKE_LIBRARY, the build tree, or the
installed package's lib/); used on its own (the C++ SDK installs this file under
share/libwake/python), $LIBWAKE_LIBRARY or the system's library path. Errors of the C library are
raised as LibwakeError with the library's own message.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import pathlib
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = ["WakeModel", "FarmResult", "LibwakeError", "model_names", "load_library", "turbine_names",
           "layout_names", "turbine_table", "layout", "validate_layout", "MAX_PROCESS_TURBINES"]

_LW_MAX_TABLE_ROWS = 512
# The processes' limit (their messages' MAX_TURBINES; common/include/wakesteer/farm_spec.hpp).
MAX_PROCESS_TURBINES = 128
_ERROR_BYTES = 512


class LibwakeError(RuntimeError):
    """A libwake call returned an error status."""

    def __init__(self, status: int, message: str, call: str):
        super().__init__(f"{call}: {message} (status {status})")
        self.status = status


class _Inflow(ctypes.Structure):
    _fields_ = [("ws_mps", ctypes.c_double), ("wd_deg", ctypes.c_double), ("ti", ctypes.c_double)]


class _FarmResult(ctypes.Structure):
    _fields_ = [(name, ctypes.POINTER(ctypes.c_double)) for name in ("ws_eff_mps", "ct", "ti_eff", "power_w")]


class _ModelConfig(ctypes.Structure):
    _fields_ = [
        ("deficit", ctypes.c_int),
        ("superposition", ctypes.c_int),
        ("deflection", ctypes.c_int),
        ("turbulence", ctypes.c_int),
        ("bastankhah_k", ctypes.c_double),
        ("niayifar_a", ctypes.c_double * 2),
        ("niayifar_use_effective_ti", ctypes.c_int),
        ("ceps", ctypes.c_double),
        ("ct_limit", ctypes.c_double),
        ("jimenez_beta", ctypes.c_double),
        ("deflection_points", ctypes.c_int),
        ("crespo_c", ctypes.c_double * 4),
    ]


class _Turbine(ctypes.Structure):
    _fields_ = [
        ("diameter_m", ctypes.c_double),
        ("hub_height_m", ctypes.c_double),
        ("n_rows", ctypes.c_int),
        ("ws_mps", ctypes.c_double * _LW_MAX_TABLE_ROWS),
        ("power_w", ctypes.c_double * _LW_MAX_TABLE_ROWS),
        ("ct", ctypes.c_double * _LW_MAX_TABLE_ROWS),
    ]


_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)
_lib = None


def _candidate_paths():
    env = os.environ.get("LIBWAKE_LIBRARY")
    if env:
        yield pathlib.Path(env)
        return
    try:
        from wakesteer.common import paths
        yield paths.libwake_library()
    except ImportError:  # the SDK's copy, outside the wakesteer package
        pass
    found = ctypes.util.find_library("wake")
    if found:
        yield pathlib.Path(found)


def load_library() -> ctypes.CDLL:
    """Load libwake once and declare its functions."""
    global _lib
    if _lib is not None:
        return _lib
    tried = []
    for path in _candidate_paths():
        tried.append(str(path))
        try:
            lib = ctypes.CDLL(str(path))
            break
        except OSError:
            continue
    else:
        raise OSError("libwake shared library not found (tried: " + ", ".join(tried) +
                      "); build it with `tools/wakesteer build` or set LIBWAKE_LIBRARY")
    sig = {
        "lw_status_message": (ctypes.c_char_p, [ctypes.c_int]),
        "lw_model_config_by_name": (ctypes.c_int, [ctypes.c_char_p, ctypes.POINTER(_ModelConfig)]),
        "lw_model_config_names": (ctypes.POINTER(ctypes.c_char_p), []),
        "lw_turbine_dtu10mw": (None, [ctypes.POINTER(_Turbine)]),
        "lw_turbine_load_csv": (ctypes.c_int, [ctypes.c_char_p, ctypes.c_double, ctypes.c_double,
                                               ctypes.POINTER(_Turbine)]),
        "lw_turbine_names": (ctypes.POINTER(ctypes.c_char_p), []),
        "lw_layout_names": (ctypes.POINTER(ctypes.c_char_p), []),
        "lw_turbine_from_spec": (ctypes.c_int, [ctypes.c_char_p, ctypes.POINTER(_Turbine), ctypes.c_char_p,
                                                ctypes.c_size_t]),
        "lw_layout_from_spec": (ctypes.c_int, [ctypes.c_char_p, ctypes.c_double, ctypes.c_int, _IP, _DP, _DP,
                                               ctypes.c_char_p, ctypes.c_size_t]),
        "lw_layout_validate": (ctypes.c_int, [ctypes.c_int, _DP, _DP, ctypes.c_double, ctypes.c_int,
                                              ctypes.c_char_p, ctypes.c_size_t]),
        "lw_turbine_power_ct": (None, [ctypes.POINTER(_Turbine), ctypes.c_double, ctypes.c_double, _DP, _DP]),
        "lw_context_create": (ctypes.c_void_p, [ctypes.c_int, ctypes.POINTER(_Turbine),
                                                ctypes.POINTER(_ModelConfig), _IP]),
        "lw_context_destroy": (None, [ctypes.c_void_p]),
        "lw_context_set_config": (ctypes.c_int, [ctypes.c_void_p, ctypes.POINTER(_ModelConfig)]),
        "lw_set_layout": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_int, _DP, _DP]),
        "lw_evaluate": (ctypes.c_int, [ctypes.c_void_p, ctypes.POINTER(_Inflow), _DP,
                                       ctypes.POINTER(_FarmResult)]),
        "lw_evaluate_batch": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(_Inflow),
                                             ctypes.c_int, _DP, _DP, _DP, _DP, _DP]),
        "lw_flow_field": (ctypes.c_int, [ctypes.c_void_p, ctypes.POINTER(_Inflow), _DP, ctypes.c_int,
                                         _DP, _DP, _DP]),
        "lw_delay_matrix": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double, _DP, _IP]),
        "lw_evaluate_delayed": (ctypes.c_int, [ctypes.c_void_p, ctypes.POINTER(_Inflow), _DP, ctypes.c_int,
                                               ctypes.c_int, _IP, _DP]),
    }
    for name, (restype, argtypes) in sig.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    _lib = lib
    return lib


def _check(status: int, call: str) -> None:
    if status != 0:
        msg = load_library().lw_status_message(status).decode()
        raise LibwakeError(status, msg, call)


def _as_doubles(values, name: str, n: Optional[int] = None) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(values, dtype=np.float64))
    if n is not None and arr.size != n:
        raise ValueError(f"{name}: expected {n} values, got {arr.size}")
    return arr


def _ptr(arr: np.ndarray, ctype=ctypes.c_double):
    return arr.ctypes.data_as(ctypes.POINTER(ctype))


def _names(array) -> list:
    out, i = [], 0
    while array[i] is not None:
        out.append(array[i].decode())
        i += 1
    return out


def model_names() -> list:
    """The named model configurations the library knows."""
    return _names(load_library().lw_model_config_names())


def turbine_names() -> list:
    """The named turbines ("dtu10mw", "v80")."""
    return _names(load_library().lw_turbine_names())


def layout_names() -> list:
    """The named layouts ("row3", "grid4x4", "hornsrev1")."""
    return _names(load_library().lw_layout_names())


def _check_spec(status: int, error, call: str) -> None:
    if status != 0:
        raise LibwakeError(status, error.value.decode(errors="replace"), call)


def _load_turbine(spec: str) -> _Turbine:
    turbine, error = _Turbine(), ctypes.create_string_buffer(_ERROR_BYTES)
    _check_spec(load_library().lw_turbine_from_spec(str(spec).encode(), ctypes.byref(turbine), error, _ERROR_BYTES),
                error, "turbine")
    return turbine


def turbine_table(spec: str = "dtu10mw") -> dict:
    """A turbine (name or PATH:D=<m>:hub=<m>) as a dict: diameter_m, hub_height_m, ws_mps, power_w, ct."""
    t = _load_turbine(spec)
    n = t.n_rows
    return {"diameter_m": t.diameter_m, "hub_height_m": t.hub_height_m, "ws_mps": np.array(t.ws_mps[:n]),
            "power_w": np.array(t.power_w[:n]), "ct": np.array(t.ct[:n])}


def layout(spec: str, turbine: str = "dtu10mw", diameter_m: Optional[float] = None,
           capacity: int = MAX_PROCESS_TURBINES):
    """(x_m, y_m) of a layout as the processes' --layout takes it, checked as they check it (no two
    turbines within one rotor diameter, 1 .. capacity turbines); names in the turbine's diameters."""
    d = float(diameter_m) if diameter_m is not None else _load_turbine(turbine).diameter_m
    x, y = np.empty(int(capacity)), np.empty(int(capacity))
    n, error = ctypes.c_int(0), ctypes.create_string_buffer(_ERROR_BYTES)
    _check_spec(load_library().lw_layout_from_spec(str(spec).encode(), d, int(capacity), ctypes.byref(n), _ptr(x),
                                                   _ptr(y), error, _ERROR_BYTES), error, "layout")
    return x[:n.value].copy(), y[:n.value].copy()


def validate_layout(x_m, y_m, min_spacing_m: float, capacity: int = MAX_PROCESS_TURBINES) -> None:
    """LibwakeError unless 1 .. capacity turbines, finite, none within min_spacing_m of another."""
    x = _as_doubles(x_m, "x_m")
    y = _as_doubles(y_m, "y_m", x.size)
    error = ctypes.create_string_buffer(_ERROR_BYTES)
    _check_spec(load_library().lw_layout_validate(x.size, _ptr(x), _ptr(y), float(min_spacing_m), int(capacity),
                                                  error, _ERROR_BYTES), error, "layout")


@dataclass
class FarmResult:
    power_w: np.ndarray
    ws_eff_mps: np.ndarray
    ct: np.ndarray
    ti_eff: np.ndarray


class WakeModel:
    """A libwake context: one turbine type, one model configuration, up to max_turbines turbines."""

    def __init__(self, model: str = "niayifar-jimenez", max_turbines: int = 128,
                 turbine_csv: Optional[str] = None, diameter_m: float = 178.3,
                 hub_height_m: float = 119.0, turbine: Optional[str] = None):
        """turbine: a name or PATH:D=<m>:hub=<m> (turbine_names()); turbine_csv with diameter_m and
        hub_height_m: the older way to give a CSV table. Neither: the DTU 10 MW."""
        lib = load_library()
        self._lib = lib
        self._config = _ModelConfig()
        _check(lib.lw_model_config_by_name(model.encode(), ctypes.byref(self._config)),
               f"model {model!r}")
        self.model = model
        self._turbine = _Turbine()
        if turbine is not None and turbine_csv is not None:
            raise ValueError("give turbine or turbine_csv, not both")
        if turbine is not None:
            self._turbine = _load_turbine(turbine)
        elif turbine_csv is None:
            lib.lw_turbine_dtu10mw(ctypes.byref(self._turbine))
        else:
            _check(lib.lw_turbine_load_csv(str(turbine_csv).encode(), diameter_m, hub_height_m,
                                           ctypes.byref(self._turbine)), f"turbine {turbine_csv}")
        status = ctypes.c_int(0)
        self._ctx = lib.lw_context_create(int(max_turbines), ctypes.byref(self._turbine),
                                          ctypes.byref(self._config), ctypes.byref(status))
        if not self._ctx:
            _check(status.value or 1, "lw_context_create")
        self.max_turbines = int(max_turbines)
        self.n_turbines = 0

    def __del__(self):
        ctx = getattr(self, "_ctx", None)
        if ctx:
            self._lib.lw_context_destroy(ctx)
            self._ctx = None

    @property
    def diameter_m(self) -> float:
        return self._turbine.diameter_m

    def set_layout(self, x_m: Sequence[float], y_m: Sequence[float]) -> None:
        x = _as_doubles(x_m, "x_m")
        y = _as_doubles(y_m, "y_m", x.size)
        _check(self._lib.lw_set_layout(self._ctx, x.size, _ptr(x), _ptr(y)), "set_layout")
        self.n_turbines = x.size

    def _yaw(self, yaw_deg) -> np.ndarray:
        if yaw_deg is None:
            return np.zeros(self.n_turbines)
        return _as_doubles(yaw_deg, "yaw_deg", self.n_turbines)

    def evaluate(self, ws_mps: float, wd_deg: float, ti: float, yaw_deg=None) -> FarmResult:
        n = self.n_turbines
        yaw = self._yaw(yaw_deg)
        out = {k: np.empty(n) for k in ("ws_eff_mps", "ct", "ti_eff", "power_w")}
        res = _FarmResult(*(_ptr(out[k]) for k in ("ws_eff_mps", "ct", "ti_eff", "power_w")))
        inflow = _Inflow(ws_mps, wd_deg, ti)
        _check(self._lib.lw_evaluate(self._ctx, ctypes.byref(inflow), _ptr(yaw), ctypes.byref(res)),
               "evaluate")
        return FarmResult(**out)

    def evaluate_batch(self, yaw_deg_ci, ws_mps, wd_deg, ti) -> FarmResult:
        """Cases [case][turbine]; ws/wd/ti scalars (one inflow) or one value per case."""
        yaw = np.ascontiguousarray(np.asarray(yaw_deg_ci, dtype=np.float64))
        if yaw.ndim != 2 or yaw.shape[1] != self.n_turbines:
            raise ValueError(f"yaw_deg_ci must be [n_cases][{self.n_turbines}]")
        n_cases = yaw.shape[0]
        ws, wd, t = (np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (ws_mps, wd_deg, ti))
        n_in = max(ws.size, wd.size, t.size)
        if n_in not in (1, n_cases):
            raise ValueError("ws/wd/ti must be scalars or have one value per case")
        # The lw_inflow array as one numpy block (ws, wd, ti a row: _Inflow's layout), not n ctypes objects.
        inflow_rows = np.empty((n_in, 3))
        inflow_rows[:, 0], inflow_rows[:, 1], inflow_rows[:, 2] = ws, wd, t
        inflows = inflow_rows.ctypes.data_as(ctypes.POINTER(_Inflow))
        out = {k: np.empty((n_cases, self.n_turbines)) for k in ("ws_eff_mps", "ct", "ti_eff", "power_w")}
        _check(self._lib.lw_evaluate_batch(self._ctx, n_cases, inflows, n_in, _ptr(yaw),
                                           _ptr(out["ws_eff_mps"]), _ptr(out["ct"]), _ptr(out["ti_eff"]),
                                           _ptr(out["power_w"])), "evaluate_batch")
        return FarmResult(**out)

    def flow_field(self, ws_mps: float, wd_deg: float, ti: float, x_m, y_m, yaw_deg=None) -> np.ndarray:
        """Hub-height wind speed at points (x_m, y_m) of any shape (same shape returned)."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        if x.shape != y.shape:
            raise ValueError("x_m and y_m must have the same shape")
        xf, yf = np.ascontiguousarray(x.ravel()), np.ascontiguousarray(y.ravel())
        out = np.empty(xf.size)
        yaw = self._yaw(yaw_deg)
        inflow = _Inflow(ws_mps, wd_deg, ti)
        _check(self._lib.lw_flow_field(self._ctx, ctypes.byref(inflow), _ptr(yaw), xf.size, _ptr(xf),
                                       _ptr(yf), _ptr(out)), "flow_field")
        return out.reshape(x.shape)

    def delay_matrix(self, ws_mps: float, wd_deg: float, dt_s: float):
        """(delay_s_ji, delay_steps_ji): advection delay from j to i and its rounded step count."""
        n = self.n_turbines
        delay_s = np.empty((n, n))
        steps = np.empty((n, n), dtype=np.intc)
        _check(self._lib.lw_delay_matrix(self._ctx, ws_mps, wd_deg, dt_s, _ptr(delay_s),
                                         _ptr(steps, ctypes.c_int)), "delay_matrix")
        return delay_s, steps

    def evaluate_delayed(self, ws_mps: float, wd_deg: float, ti: float, yaw_deg_ki, k: int,
                         delay_steps_ji) -> np.ndarray:
        """Power of each turbine at step k of a yaw trajectory [step][turbine] with delayed wakes."""
        yaw = np.ascontiguousarray(np.asarray(yaw_deg_ki, dtype=np.float64))
        if yaw.ndim != 2 or yaw.shape[1] != self.n_turbines:
            raise ValueError(f"yaw_deg_ki must be [n_steps][{self.n_turbines}]")
        steps = np.ascontiguousarray(np.asarray(delay_steps_ji, dtype=np.intc))
        if steps.shape != (self.n_turbines, self.n_turbines):
            raise ValueError("delay_steps_ji must be [n][n]")
        out = np.empty(self.n_turbines)
        inflow = _Inflow(ws_mps, wd_deg, ti)
        _check(self._lib.lw_evaluate_delayed(self._ctx, ctypes.byref(inflow), _ptr(yaw), yaw.shape[0],
                                             int(k), _ptr(steps, ctypes.c_int), _ptr(out)),
               "evaluate_delayed")
        return out

    def turbine_power_ct(self, ws_mps: float, yaw_deg: float = 0.0):
        p, c = ctypes.c_double(), ctypes.c_double()
        self._lib.lw_turbine_power_ct(ctypes.byref(self._turbine), ws_mps, yaw_deg, ctypes.byref(p),
                                      ctypes.byref(c))
        return p.value, c.value
