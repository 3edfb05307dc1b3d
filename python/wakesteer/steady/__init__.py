"""Steady-state farm analysis over libwake: wind roses (windrose) and annual energy over a rose
with and without yaw (aep)."""
