"""Wind roses: the probability of each (wind direction, wind speed) bin of a site, as FLORIS's
`WindRose` and PyWake's `aep()` take them.

    rose = load_wind_rose("hornsrev1")                # a named rose (ROSES), or a CSV file path
    rose = load_wind_rose("my_site.csv", turbine_ws_mps=table_ws)   # refuses ws outside the table
    rose.wd_deg, rose.ws_mps, rose.freq, rose.ti      # one value a bin (numpy arrays)

A rose file is CSV: lines starting with '#' are comments, then a header naming the columns
`wd_deg,ws_mps,freq` and optionally `ti` (any order; no other column), then one bin a line. `freq` is
the probability of the bin (not a count, not a percentage); the frequencies may sum to less than one
(a rose that leaves out calms or storms) but not to more. Without a `ti` column every bin takes the
caller's default TI. Anything else — a missing column, a word where a number belongs, a negative or
NaN frequency, a wd outside [0, 360), a non-positive ws, a TI outside (0, 1), the same bin twice, a
sum above 1 + 1e-9, a ws outside the turbine's table — is a WindRoseError naming the file and line.
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

DATA_DIR = pathlib.Path(__file__).resolve().parent / "data"
# Named roses: name -> (file in DATA_DIR, what it is).
ROSES = {
    "hornsrev1": ("hornsrev1_wind_rose.csv",
                  "Horns Rev 1, PyWake 2.6.20's Hornsrev1Site at 1 deg x 1 m/s (wd 0-359, ws 3-25), TI 0.1"),
}
REQUIRED_COLUMNS = ("wd_deg", "ws_mps", "freq")
OPTIONAL_COLUMNS = ("ti",)
SUM_TOLERANCE = 1e-9      # a rose's frequencies may exceed 1 by round-off only
BIN_KEY_DECIMALS = 9      # bins closer than this (deg, m/s) are the same bin


class WindRoseError(ValueError):
    """A wind rose that cannot be used; the message names the file and line."""


@dataclass(frozen=True)
class WindRose:
    wd_deg: np.ndarray   # [bin]
    ws_mps: np.ndarray   # [bin]
    freq: np.ndarray     # [bin] probability
    ti: np.ndarray       # [bin]
    source: str          # the name or the path it came from

    @property
    def n_bins(self) -> int:
        return int(self.freq.size)

    def wd_axis(self) -> np.ndarray:
        return np.unique(self.wd_deg)

    def ws_axis(self) -> np.ndarray:
        return np.unique(self.ws_mps)


def rose_names() -> list:
    return sorted(ROSES)


def rose_path(spec: str) -> pathlib.Path:
    """The file of a named rose, or spec itself as a path."""
    if spec in ROSES:
        return DATA_DIR / ROSES[spec][0]
    return pathlib.Path(spec)


def _number(text: str, column: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise WindRoseError(f"{where}: {column} {text.strip()!r} is not a number") from None


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _header(cells: Sequence[str], where: str) -> dict:
    names = [c.strip() for c in cells]
    if _is_number(names[0]):
        raise WindRoseError(f"{where}: no header before the first bin (wd_deg,ws_mps,freq[,ti])")
    unknown = [n for n in names if n not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    if unknown:
        raise WindRoseError(f"{where}: unknown column {unknown[0]!r} (columns: wd_deg,ws_mps,freq[,ti])")
    if len(set(names)) != len(names):
        raise WindRoseError(f"{where}: a column named twice in the header")
    missing = [n for n in REQUIRED_COLUMNS if n not in names]
    if missing:
        raise WindRoseError(f"{where}: missing column {missing[0]!r} (header needs wd_deg,ws_mps,freq[,ti])")
    return {n: k for k, n in enumerate(names)}


def _check_bin(wd: float, ws: float, freq: float, ti: float, where: str) -> None:
    if not (math.isfinite(freq) and freq >= 0.0):
        raise WindRoseError(f"{where}: freq {freq!r} must be a finite probability >= 0")
    if not (math.isfinite(wd) and 0.0 <= wd < 360.0):
        raise WindRoseError(f"{where}: wd_deg {wd!r} must lie in [0, 360)")
    if not (math.isfinite(ws) and ws > 0.0):
        raise WindRoseError(f"{where}: ws_mps {ws!r} must be finite and > 0")
    if not (math.isfinite(ti) and 0.0 < ti < 1.0):
        raise WindRoseError(f"{where}: ti {ti!r} must lie in (0, 1)")


def parse_wind_rose(text: str, source: str, default_ti: float = 0.07,
                    turbine_ws_mps: Optional[Sequence[float]] = None) -> WindRose:
    """A rose from CSV text; source names it in errors. turbine_ws_mps: the turbine's table speeds
    (a bin outside [first, last] is refused)."""
    columns, rows, lines_of, seen = None, [], [], {}
    ws_range = (float(turbine_ws_mps[0]), float(turbine_ws_mps[-1])) if turbine_ws_mps is not None else None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}:{number}"
        cells = line.split(",")
        if columns is None:
            columns = _header(cells, where)
            continue
        if len(cells) != len(columns):
            raise WindRoseError(f"{where}: {len(cells)} values, the header has {len(columns)} columns")
        values = {n: _number(cells[k], n, where) for n, k in columns.items()}
        wd, ws, freq = values["wd_deg"], values["ws_mps"], values["freq"]
        ti = values.get("ti", default_ti)
        _check_bin(wd, ws, freq, ti, where)
        if ws_range is not None and not (ws_range[0] <= ws <= ws_range[1]):
            raise WindRoseError(f"{where}: ws_mps {ws:g} lies outside the turbine's table "
                                f"({ws_range[0]:g} to {ws_range[1]:g} m/s)")
        key = (round(wd, BIN_KEY_DECIMALS), round(ws, BIN_KEY_DECIMALS))
        if key in seen:
            raise WindRoseError(f"{where}: the bin wd {wd:g} deg, ws {ws:g} m/s is already on line {seen[key]}")
        seen[key] = number
        rows.append((wd, ws, freq, ti))
        lines_of.append(number)
    if columns is None:
        raise WindRoseError(f"{source}: no header (wd_deg,ws_mps,freq[,ti])")
    if not rows:
        raise WindRoseError(f"{source}: no bin after the header")
    data = np.array(rows, dtype=float)
    running = np.cumsum(data[:, 2])
    over = np.nonzero(running > 1.0 + SUM_TOLERANCE)[0]
    if over.size:
        raise WindRoseError(f"{source}:{lines_of[over[0]]}: the frequencies reach {running[over[0]]:.12g} here, "
                            f"above 1 (freq is each bin's probability; the sum may be at most 1 + {SUM_TOLERANCE:g})")
    return WindRose(wd_deg=data[:, 0].copy(), ws_mps=data[:, 1].copy(), freq=data[:, 2].copy(),
                    ti=data[:, 3].copy(), source=source)


def load_wind_rose(spec: str, default_ti: float = 0.07,
                   turbine_ws_mps: Optional[Sequence[float]] = None) -> WindRose:
    """A named rose (rose_names()) or a CSV file; WindRoseError for anything that is not a rose."""
    path = rose_path(spec)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        known = ", ".join(rose_names())
        raise WindRoseError(f"wind rose {spec!r}: cannot be read ({e.__class__.__name__}: {e}); "
                            f"named roses: {known}") from None
    return parse_wind_rose(text, spec if spec in ROSES else str(path), default_ti, turbine_ws_mps)
