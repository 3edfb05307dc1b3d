"""Reliability rigs: fault trials (kill / stop the processes), hardware-in-the-loop pacing (hil),
injected failures and the long soak."""
