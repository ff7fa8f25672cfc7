#!/usr/bin/env bash
# Regenerates the learning tables (printed, Markdown) and figures (figures/) of docs/results/baselines/README.md
# from the run logs committed under runs/ and the authors' curves in published_curves.csv (made by published.py).
# Usage: bash report.sh   (TABLES_ONLY=1: the tables only, the figures left as they are; ../update_page.py
# baselines puts the tables into README.md)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
R="$here/runs"
cd "$here/../../.."
. "$here/../report_lib.sh"
family() { for agent in "$@"; do for task in halfcheetah hopper; do
  [ -d "$R/$task/$agent" ] && echo "$R/$task/$agent"; done; done; }

echo "### Return at 100k steps (the last evaluation)"
analysis table "$R" --labels folder --transpose --last 1 --no-aggregates
echo "### Mean return over the 11 evaluations from 0 to 100k steps (how early it learns)"
analysis table "$R" --labels folder --transpose --last 11 --no-aggregates
for task in halfcheetah hopper; do
  echo "### $task: diagnostics, averaged over the updates between 95k and 100k steps"
  analysis table "$R/$task" --labels folder --last 1 --decimals 3 \
      --column critic_q1,q_bias,actor_std,alpha,icm_intrinsic_reward,bac_exploit_gap,alh_hypothesis_norm,anchor_positive_frac
done
# Two figures per task, each family (here: its runs' folders) in figures/<family>/, the TD3 family against the
# authors' curves of its members. Usage: plot_family FAMILY REFERENCE_CSV|- AGENT...
plot_family() { local out=$1 reference=(); [ "$2" = - ] || reference=(--reference "$2"); shift 2
  mapfile -t dirs < <(family "$@")
  if [ ${#dirs[@]} -gt 0 ]; then figure curves "${dirs[@]}" --labels folder "${reference[@]}" --out "$here/figures/$out"; fi; }
plot_family td3_family "$here/published_curves.csv" ddpg td3 nnac alh b2pd_td3
plot_family sac_family - sac icm bac b2pd_sac
