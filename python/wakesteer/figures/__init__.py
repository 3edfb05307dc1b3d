"""Pictures: the learning curve of a run (plot_run) and the simulator's flow field and delays
(sim_figures)."""
