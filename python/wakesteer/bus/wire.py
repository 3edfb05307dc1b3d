"""The two messages the training env reads every 5 s sample, decoded from their LCM bytes without
the generated classes: farm_measurements_t (header and per-turbine arrays) and inflow_truth_t."""
from __future__ import annotations

import struct

import numpy as np


def meas_dtype():
    """farm_measurements_t's wire layout (LCM: big-endian, fixed arrays) as a numpy record."""
    return np.dtype([("fp", ">u8"), ("run_id", ">i8"), ("env_id", ">i4"), ("episode", ">i8"), ("seq", ">i8"),
                     ("t_s", ">f8"), ("n_turbines", ">i4"), ("ws_mps", ">f8", 128), ("wd_deg", ">f8", 128),
                     ("yaw_offset_deg", ">f8", 128), ("nacelle_heading_deg", ">f8", 128), ("power_w", ">f8", 128),
                     ("status", ">i4", 128)])


# The fixed head of both messages the env reads per 5 s sample: the fingerprint and header_t
# (run_id, env_id, episode, seq, t_s), then farm_measurements_t's n_turbines or inflow_truth_t's
# (ws, wd, ti). Read with one struct call a message: the generated Python decoders cost about
# 20 us a message, and 30 farms send 24 of them an agent step each.
MEAS_HEAD = struct.Struct(">Qqiqqdi")
TRUTH = struct.Struct(">Qqiqqdddd")


class Meas:
    """A farm_measurements_t's header, its per-turbine arrays read from the bytes when used."""
    __slots__ = ("env_id", "episode", "seq", "t_s", "_data")
    _OFFSETS = {k: meas_dtype().fields[k][1] for k in ("ws_mps", "wd_deg", "yaw_offset_deg", "power_w")}

    def __init__(self, data: bytes, head):
        _, _, self.env_id, self.episode, self.seq, self.t_s, _ = head
        self._data = data

    def _array(self, name: str) -> np.ndarray:
        return np.frombuffer(self._data, ">f8", count=128, offset=self._OFFSETS[name])

    ws_mps = property(lambda self: self._array("ws_mps"))
    wd_deg = property(lambda self: self._array("wd_deg"))
    yaw_offset_deg = property(lambda self: self._array("yaw_offset_deg"))
    power_w = property(lambda self: self._array("power_w"))


class Truth:
    """An inflow_truth_t's values (ws_mps, wd_deg, ti) and header fields."""
    __slots__ = ("run_id", "env_id", "episode", "ws_mps", "wd_deg", "ti")

    def __init__(self, fields):
        _, self.run_id, self.env_id, self.episode, _, _, self.ws_mps, self.wd_deg, self.ti = fields
