#!/usr/bin/env bash
# Regenerates stage 2's tables of docs/results/b2pd_study.md from the run logs committed under stage2/.
# Usage: bash report2.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
S="$here/stage2"
cd "$here/../../.."
analysis() { python -m pixel_b2pd.analysis "$@"; }
echo "### Return at 50k steps (the last evaluation)"
analysis table "$S" --labels folder --transpose --last 1 --no-aggregates
echo "### Mean return over the 11 evaluations from 0 to 50k steps (how early it learns)"
analysis table "$S" --labels folder --transpose --last 11 --no-aggregates
for task in hopper inverted_double_pendulum; do
  echo "### $task: diagnostics, averaged over the updates between 45k and 50k steps"
  analysis table "$S/$task" --labels folder --last 1 --decimals 2 \
      --column alpha,actor_std,critic_q1,prior_kl,candidate_action_std,candidate_q_std,anchor_positive_frac,anchor_beats_mode_frac
done
analysis curves "$S" --labels folder --out "$here/figures" > /dev/null
analysis b2pd-diagnostics "$S/hopper" "$S/inverted_double_pendulum" --labels folder --out "$here/figures" > /dev/null
