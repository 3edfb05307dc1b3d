"""Reinforcement learning on the envs: SAC (sac), its loop (loop), checkpoints, whole runs (training),
configs (config, configs/), export to the controller's policy file (export, torchscript_actor) and the
farm training with the paper's evaluation (farm: `wakesteer train`)."""
