#!/usr/bin/env bash
# Regenerates stage 1's tables (printed, Markdown) and figures (figures/) of docs/results/b2pd_study.md
# from the run logs committed under stage1/. Usage: bash report.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
S="$here/stage1"
cd "$here/../../.."
analysis() { python -m pixel_b2pd.analysis "$@"; }
echo "### Return at 30k frames (the last evaluation)"
analysis table "$S" --labels folder --transpose --last 1 --no-aggregates
echo "### Mean return over the 7 evaluations from 0 to 30k frames (how early it learns)"
analysis table "$S" --labels folder --transpose --last 7 --no-aggregates
echo "### Where the 100 recorded episodes at 30k end"
scratch=$(mktemp -d)
analysis toy-heatmap "$S" --labels folder --checkpoints 30000 --endings --out "$scratch" | grep '^|'
rm -r "$scratch"
echo "### Diagnostics, averaged over the updates between 25k and 30k frames"
analysis table "$S" --labels folder --last 1 --decimals 2 \
    --column alpha,actor_std,critic_q1,prior_kl,candidate_action_std,candidate_q_std,anchor_positive_frac
main=("$S/sac" "$S/sac_fixed" "$S/b2pd_nll" "$S/b2pd_nll_prior" "$S/b2pd_kl_sg_prior" "$S/b2pd_rkl_prior"
      "$S/b2pd_mse_prior" "$S/b2pd_mse_sample_prior")
analysis curves "${main[@]}" --labels folder --out "$here/figures" > /dev/null
analysis b2pd-diagnostics "$S/sac" "$S/b2pd_nll" "$S/b2pd_nll_prior" "$S/b2pd_kl_sg" "$S/b2pd_kl_sg_prior" \
    "$S/b2pd_rkl" "$S/b2pd_rkl_prior" --labels folder --out "$here/figures" > /dev/null
analysis toy-heatmap "${main[@]}" --labels folder --checkpoints 30000 --out "$here/figures" > /dev/null
