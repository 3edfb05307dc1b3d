"""Benchmarks that print one JSON line: libwake (wake), the trainer (train), AEP against PyWake (aep)
and SAC on Pendulum (sac_pendulum)."""
