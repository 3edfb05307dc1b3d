"""Steady annual energy production (AEP) of a farm over a wind rose, with libwake.

    from wakesteer.steady.aep import steady_aep
    result = steady_aep(model, rose, yaw_table=None)     # model: a WakeModel with its layout set
    result.greedy_gwh, result.no_wake_gwh, result.per_bin_w ...

AEP as PyWake 2.6.20's `SimulationResult.aep()` defines it (normalize_probabilities=False): the sum
over bins of each bin's probability times the farm's power in it, times 24 * 365 hours, in GWh. The
no-wake AEP is `aep(with_wake_loss=False)`: every turbine at the bin's free-stream speed, unyawed.
With a yaw table (the controller's lut format, controller/core/yaw_table.hpp) each bin's yaw is the
table's at the bin's (wd, ws), interpolated as the controller interpolates it (YawTable::lookup).
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Optional

import numpy as np

from wakesteer.steady.windrose import WindRose

HOURS_PER_YEAR = 24.0 * 365.0   # PyWake's aep()
W_TO_GWH_PER_H = 1e-9
YAW_TABLE_FORMAT, YAW_TABLE_VERSION = "wakesteer-yaw-table", 1
MAX_WORKERS = 16
LAYOUT_TOL_M = 0.5              # a table's layout against the farm's (the controller's kLayoutTolM)


class YawTableError(ValueError):
    """A yaw table file that cannot be used for this farm."""


@dataclass(frozen=True)
class YawTable:
    x_m: np.ndarray
    y_m: np.ndarray
    wd_deg: np.ndarray        # [K] ascending in [0, 360)
    ws_mps: np.ndarray        # [L] ascending
    yaw_deg: np.ndarray       # [L][K][N]
    periodic: bool

    def lookup(self, wd_deg: np.ndarray, ws_mps: np.ndarray) -> np.ndarray:
        """[bin][turbine] offsets: linear in wd (across 360 when periodic, greedy outside a sector
        otherwise), linear in ws clamped to the axis' ends — YawTable::lookup, vectorised."""
        wd = np.mod(np.asarray(wd_deg, float), 360.0)
        ws = np.asarray(ws_mps, float)
        k_axis, l_axis = self.wd_deg, self.ws_mps
        K = k_axis.size
        inside = (wd >= k_axis[0]) & (wd <= k_axis[-1])
        k0 = np.clip(np.searchsorted(k_axis, wd, side="right") - 1, 0, K - 1)
        k1 = np.minimum(k0 + 1, K - 1)
        span = np.where(k1 > k0, k_axis[k1] - k_axis[k0], 1.0)
        wk = np.where(k1 > k0, (wd - k_axis[k0]) / span, 0.0)
        if self.periodic:
            gap = k_axis[0] + 360.0 - k_axis[-1]
            across = ~inside
            k0 = np.where(across, K - 1, k0)
            k1 = np.where(across, 0, k1)
            wk = np.where(across, np.where(wd >= k_axis[-1], wd - k_axis[-1], wd + 360.0 - k_axis[-1]) / gap, wk)
            valid = np.ones_like(inside)
        else:
            valid = inside
        l0 = np.clip(np.searchsorted(l_axis, ws, side="right") - 1, 0, l_axis.size - 1)
        l1 = np.minimum(l0 + 1, l_axis.size - 1)
        wl = np.where((l1 > l0) & (ws > l_axis[0]),
                      (ws - l_axis[l0]) / np.where(l1 > l0, l_axis[l1] - l_axis[l0], 1.0), 0.0)
        wl = np.clip(wl, 0.0, 1.0)
        y = self.yaw_deg
        wk, wl = wk[:, None], wl[:, None]
        lo = (1.0 - wk) * y[l0, k0] + wk * y[l0, k1]
        hi = (1.0 - wk) * y[l1, k0] + wk * y[l1, k1]
        out = (1.0 - wl) * lo + wl * hi
        out[~valid] = 0.0
        return out


def yaw_table_from_dict(t: dict, source: str) -> YawTable:
    if t.get("format") != YAW_TABLE_FORMAT or t.get("version") != YAW_TABLE_VERSION:
        raise YawTableError(f"{source}: not a {YAW_TABLE_FORMAT} version {YAW_TABLE_VERSION} file")
    try:
        x = np.asarray(t["layout"]["x_m"], float)
        y = np.asarray(t["layout"]["y_m"], float)
        wd = np.asarray(t["wd_deg"], float)
        ws = np.asarray(t["ws_mps"], float)
        yaw = np.asarray(t["yaw_deg"], float)
    except (KeyError, TypeError, ValueError) as e:
        raise YawTableError(f"{source}: malformed yaw table ({e.__class__.__name__}: {e})") from None
    if yaw.shape != (ws.size, wd.size, x.size):
        raise YawTableError(f"{source}: yaw_deg is {list(yaw.shape)}, needs [ws {ws.size}][wd {wd.size}][turbine {x.size}]")
    if not (np.all(np.isfinite(yaw)) and np.all(np.diff(wd) > 0) and np.all(np.diff(ws) > 0)):
        raise YawTableError(f"{source}: axes must ascend and every offset be finite")
    step_max = float(np.max(np.diff(wd))) if wd.size > 1 else 0.0
    periodic = wd.size > 1 and wd[0] + 360.0 - wd[-1] <= step_max + 1e-9
    return YawTable(x, y, wd, ws, yaw, periodic)


def load_yaw_table(path: str, x_m=None, y_m=None) -> YawTable:
    """A table file; with x_m, y_m it must be this farm's (YawTableError naming the turbine)."""
    try:
        t = json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError) as e:
        raise YawTableError(f"yaw table {path}: cannot be read ({e.__class__.__name__}: {e})") from None
    table = yaw_table_from_dict(t, f"yaw table {path}")
    if x_m is not None:
        check_table_fits(table, x_m, y_m, f"yaw table {path}")
    return table


def check_table_fits(table: YawTable, x_m, y_m, source: str) -> None:
    x, y = np.asarray(x_m, float), np.asarray(y_m, float)
    if table.x_m.size != x.size:
        raise YawTableError(f"{source} is for {table.x_m.size} turbines, the farm has {x.size}")
    bad = np.nonzero((np.abs(table.x_m - x) > LAYOUT_TOL_M) | (np.abs(table.y_m - y) > LAYOUT_TOL_M))[0]
    if bad.size:
        raise YawTableError(f"{source}: its turbine {int(bad[0])} is not where the farm's is")


@dataclass
class SteadyAep:
    order: np.ndarray            # the rose's bins in evaluation order (sorted by wd, then ws)
    farm_power_w: dict           # "greedy" / "steady_optimal" / "no_wake" -> [bin] farm power, rose order
    aep_gwh: dict                # the same keys -> GWh


def aep_gwh(freq: np.ndarray, farm_power_w: np.ndarray) -> float:
    return float(np.sum(freq * farm_power_w) * HOURS_PER_YEAR * W_TO_GWH_PER_H)


def farm_power_over_rose(models, rose: WindRose, yaw_deg_bi: Optional[np.ndarray] = None) -> np.ndarray:
    """[bin] farm power [W], bins in the rose's order; yaw_deg_bi [bin][turbine] (None: greedy).
    models: a WakeModel with its layout set, or several alike (same model, turbine and layout): the
    bins are split into one block of wind directions each, evaluated in threads (libwake's calls let
    go of Python's lock; every bin is independent, so the result is the same bit for bit). The bins
    are evaluated sorted by wd so that libwake computes each direction's geometry once."""
    models = list(models) if isinstance(models, (list, tuple)) else [models]
    n_turbines = models[0].n_turbines
    order = np.lexsort((rose.ws_mps, rose.wd_deg))
    yaw = np.zeros((rose.n_bins, n_turbines)) if yaw_deg_bi is None else np.asarray(yaw_deg_bi, float)
    ws, wd, ti, yaw = rose.ws_mps[order], rose.wd_deg[order], rose.ti[order], yaw[order]
    # Block edges on changes of wd, so that no direction's geometry is computed twice.
    starts = np.flatnonzero(np.r_[True, wd[1:] != wd[:-1]])
    cuts = [0] + [int(starts[min(len(starts) - 1, round(k * len(starts) / len(models)))]) for k in range(1, len(models))]
    cuts = sorted(set(cuts)) + [rose.n_bins]
    farm = np.empty(rose.n_bins)

    def run(k: int) -> None:
        a, b = cuts[k], cuts[k + 1]
        farm[a:b] = models[k].evaluate_batch(yaw[a:b], ws[a:b], wd[a:b], ti[a:b]).power_w.sum(axis=1)

    if len(cuts) == 2:
        run(0)
    else:
        with ThreadPoolExecutor(max_workers=len(cuts) - 1) as pool:
            list(pool.map(run, range(len(cuts) - 1)))
    out = np.empty(rose.n_bins)
    out[order] = farm
    return out


def no_wake_power(model, rose: WindRose) -> np.ndarray:
    """[bin] farm power with every turbine in the free stream, unyawed."""
    model = model[0] if isinstance(model, (list, tuple)) else model
    per_turbine = {ws: model.turbine_power_ct(float(ws))[0] for ws in np.unique(rose.ws_mps)}
    return np.array([per_turbine[ws] for ws in rose.ws_mps]) * model.n_turbines


def steady_aep(models, rose: WindRose, yaw_deg_bi: Optional[np.ndarray] = None) -> dict:
    """{"greedy", "no_wake"[, "steady_optimal"]} -> [bin] farm power [W] (rose order)."""
    powers = {"greedy": farm_power_over_rose(models, rose), "no_wake": no_wake_power(models, rose)}
    if yaw_deg_bi is not None:
        powers["steady_optimal"] = farm_power_over_rose(models, rose, yaw_deg_bi)
    return powers


def default_workers() -> int:
    """Threads for the AEP: the CPUs this process may use, at most MAX_WORKERS."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, n))


def sector_of(wd_deg: np.ndarray, n_sectors: int) -> np.ndarray:
    """Sector index of each wd: n_sectors equal sectors, sector k centred on k * 360 / n_sectors."""
    width = 360.0 / n_sectors
    return (np.floor(np.mod(np.asarray(wd_deg, float) + 0.5 * width, 360.0) / width).astype(int)) % n_sectors


def sha256_file(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()
