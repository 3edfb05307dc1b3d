"""WakeSteer's trainer: SAC (sac.py), config and run folders (config.py), checkpoints
(checkpoint.py), export to TorchScript and the controller's C policy (export.py)."""
