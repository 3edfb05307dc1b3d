"""The experiments over the lower layers: eval, the demo table, the benchmark, the reproduction
and its model selection, the look-up table (lut), AEP campaigns, replay, ablations, the estimate
sweep, paired statistics and the results documents."""
