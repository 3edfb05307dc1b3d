#!/usr/bin/env bash
# The issue-13 ablation of docs/journal.md: 100 k SAC-MPC transitions a run, seeds 1 and 2, one run
# at a time (2 cores), run folders in RUNS (outside the work tree), then the table and the figure.
#   docs/results/ablations/ablation_runs.sh [RUNS]        about 8 minutes a run on the project's 2-core machine
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-$HOME/wakesteer-ablation}"
run() {  # name seed overrides...
  local name=$1 seed=$2; shift 2
  tools/wakesteer train --config python/wakesteer/rl/configs/sac-mpc.toml --no-progress \
    --set run.total_steps=100000 --set run.runs_dir="$RUNS" --set run.name="$name" --set sac.seed="$seed" \
    --set farm.inflow_action=estimate --set sac.action_prior_l2=0 --set farm.reward_offset=0.65 "$@"  # that day's config
}
ABS="--set farm.wd_action=absolute --set farm.reward_offset=0"
REL="--set farm.wd_action=relative --set farm.obs_window_s=300 --set farm.reward_offset=0"
for s in 1 2; do
  run single-s$s $s $ABS --set farm.obs_window_s=5
  run mean60-s$s $s $ABS --set farm.obs_window_s=60
  run mean300-rel-s$s $s $REL --set farm.wd_relative_deg=5
  run mean300-rel2-s$s $s $REL --set farm.wd_relative_deg=2
  run mean300-rel2-off-s$s $s                                  # the shipped config of that day
  run mean300-rel2-off-lag0-s$s $s --set sac.update_lag=0      # issue 12: lockstep
done
tools/wakesteer ablation "$RUNS" --json docs/results/ablations/ablation.json \
  --sweep docs/results/ablations/estimate_sweep.json --figure docs/figures/ablation_estimates.png
