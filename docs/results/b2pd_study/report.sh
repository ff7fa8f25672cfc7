#!/usr/bin/env bash
# Regenerates one stage's tables (printed, Markdown) and figures (figures/) of docs/results/b2pd_study.md from
# the run logs committed under stage<STAGE>/. Usage: bash report.sh STAGE   (1, 1_100k, 2, 2_100k or 3)
# Stage 1_100k scores its runs at each of the paper's checkpoints (30k, 50k, 100k frames). Stage 2_100k reads
# the backbones' and the default b2pd agents' runs from the baselines' logs (docs/results/baselines/runs, the
# same runs serve both) and its ablations from stage2_100k/. Stage 3 (pixels) writes its figures to
# figures/pixels/. TABLES_ONLY=1 prints the tables and leaves the figures as they are; ../update_page.py STAGE
# puts the tables into the study page.
set -euo pipefail
stage=${1:?usage: report.sh STAGE (1, 1_100k, 2, 2_100k or 3)}
here="$(cd "$(dirname "$0")" && pwd)"
S="$here/stage$stage"
cd "$here/../../.."
. "$here/../report_lib.sh"
# Stage 1's diagnostics columns, in its tables' order.
toy_diagnostics=alpha,actor_std,critic_q1,prior_kl,candidate_action_std,candidate_q_std,anchor_beats_mode_frac,anchor_positive_frac
# Stage 2's (both step budgets), in its tables' order.
state_diagnostics=alpha,actor_std,critic_q1,prior_kl,candidate_action_std,candidate_q_std,anchor_positive_frac,anchor_beats_mode_frac

# The table of where each configuration's recorded episodes end, at the CHECKPOINTS given.
endings() { analysis toy-heatmap "$S" --labels folder --checkpoints "$1" --endings-only; }

# The tables of a toy stage run to 30k frames (stages 1 and 3): the return at 30k (with the IQM and mean over
# runs where AGGREGATES is empty; "--no-aggregates" leaves them out), the mean over its 7 evaluations, where
# its recorded episodes end, and the diagnostics COLUMNS given. Usage: toy_tables_30k COLUMNS AGGREGATES
toy_tables_30k() {
  echo "### Return at 30k frames (the last evaluation)"
  analysis table "$S" --labels folder --transpose --last 1 $2
  echo "### Mean return over the 7 evaluations from 0 to 30k frames (how early it learns)"
  analysis table "$S" --labels folder --transpose --last 7 --no-aggregates
  echo "### Where the 100 recorded episodes at 30k end"
  endings 30000
  echo "### Diagnostics, averaged over the updates between 25k and 30k frames"
  analysis table "$S" --labels folder --last 1 --decimals 2 --column "$1"
}

stage1() {
  # Three seeds each: an IQM of three runs trims none of them, so it would repeat the mean.
  toy_tables_30k "$toy_diagnostics" --no-aggregates
  main=("$S/sac" "$S/sac_fixed" "$S/b2pd_nll" "$S/b2pd_nll_prior" "$S/b2pd_kl_sg_prior" "$S/b2pd_rkl_prior"
        "$S/b2pd_mse_prior" "$S/b2pd_mse_sample_prior")
  figure curves "${main[@]}" --labels folder --out "$here/figures"
  figure b2pd-diagnostics "$S/sac" "$S/b2pd_nll" "$S/b2pd_nll_prior" "$S/b2pd_kl_sg" "$S/b2pd_kl_sg_prior" \
      "$S/b2pd_rkl" "$S/b2pd_rkl_prior" --labels folder --out "$here/figures"
  figure toy-heatmap "${main[@]}" --labels folder --checkpoints 30000 --out "$here/figures"
  # The fixed temperature with either prior; the prior's options one at a time (rkl, the tuned temperature)
  # between the shipped and the non-collapsing prior, and the latter's two zeta alternatives.
  local fixed=("$S/sac_fixed") reading option
  for reading in nll kl_sg rkl mse mse_sample; do fixed+=("$S/b2pd_${reading}_fixed" "$S/b2pd_${reading}_prior_fixed"); done
  figure curves "${fixed[@]}" --labels folder --out "$here/figures/fixed"
  local options=("$S/b2pd_rkl")
  for option in unclipped kl_mean kl_half q_normalize; do options+=("$S/b2pd_rkl_$option"); done
  options+=("$S/b2pd_rkl_prior" "$S/b2pd_rkl_prior_zeta_positive" "$S/b2pd_rkl_prior_policy_mean")
  figure b2pd-diagnostics "${options[@]}" --labels folder --out "$here/figures/prior_options"
  figure curves "${options[@]}" --labels folder --out "$here/figures/prior_options"
}

stage1_100k() {
  local frames
  for frames in 30000 50000 100000; do
    echo "### Return at ${frames%000}k frames"
    analysis table "$S" --labels folder --transpose --last 1 --until "$frames" --no-aggregates
  done
  echo "### Mean return over the 21 evaluations from 0 to 100k frames (how early it learns)"
  analysis table "$S" --labels folder --transpose --last 21 --no-aggregates
  echo "### Where the 100 recorded episodes end at each checkpoint"
  endings 30000,50000,100000
  echo "### Diagnostics, averaged over the updates between 95k and 100k frames"
  analysis table "$S" --labels folder --last 1 --decimals 2 --column "$toy_diagnostics"
  figure curves "$S" --labels folder --out "$here/figures/100k"
  figure b2pd-diagnostics "$S" --labels folder --out "$here/figures/100k"
  figure toy-heatmap "$S" --labels folder --checkpoints 30000,50000,100000 --out "$here/figures/100k"
}

stage2() {
  echo "### Return at 50k steps (the last evaluation)"
  analysis table "$S" --labels folder --transpose --last 1 --no-aggregates
  echo "### Mean return over the 11 evaluations from 0 to 50k steps (how early it learns)"
  analysis table "$S" --labels folder --transpose --last 11 --no-aggregates
  for task in hopper inverted_double_pendulum; do
    echo "### $task: diagnostics, averaged over the updates between 45k and 50k steps"
    analysis table "$S/$task" --labels folder --last 1 --decimals 2 \
        --column "$state_diagnostics"
  done
  figure curves "$S" --labels folder --out "$here/figures"
  figure b2pd-diagnostics "$S/hopper" "$S/inverted_double_pendulum" --labels folder --out "$here/figures"
}

# Stage 2_100k's aggregates normalise each task's scores by D4RL's reference returns (a random policy's and an
# expert SAC policy's; Fu et al. 2020, "D4RL: Datasets for Deep Data-Driven Reinforcement Learning"): fixed, so
# that a new run moves no other configuration's IQM, where the min-max of the runs moved them all.
reference_ranges=(--score-range halfcheetah=-280.18,12135 --score-range hopper=-20.27,3234.3)

stage2_100k() {
  local baselines="$here/../baselines/runs" runs=() task agent
  for task in halfcheetah hopper; do for agent in sac b2pd_sac td3 b2pd_td3; do
    [ -d "$baselines/$task/$agent" ] && runs+=("$baselines/$task/$agent"); done; done
  [ -d "$S" ] && runs+=("$S")
  echo "### Return at 100k steps (the last evaluation), and the IQM and mean over both tasks' runs"
  # td3_delay1 between TD3 and b2pd_td3: the delay's share, then B2PD's; each b2pd agent against each of its
  # ablations (b2pd_td3 over b2pd_td3_xi0: what the part the ablation removes adds).
  local improvements=() ablation
  compgen -G "$S/*/td3_delay1" > /dev/null && improvements=(--improvement td3_delay1 td3 --improvement b2pd_td3 td3_delay1)
  for ablation in $(find "$S" -mindepth 2 -maxdepth 2 -type d -name 'b2pd_*_*' -printf '%f\n' | sort -u); do
    improvements+=(--improvement "$(cut -d_ -f1-2 <<<"$ablation")" "$ablation")
  done
  analysis table "${runs[@]}" --labels folder --transpose --last 1 "${reference_ranges[@]}" "${improvements[@]}"
  echo "### Mean return over the 11 evaluations from 0 to 100k steps (how early it learns)"
  analysis table "${runs[@]}" --labels folder --transpose --last 11 --no-aggregates
  # This stage scores the last evaluation alone; hopper's return moves by hundreds between evaluations, so the
  # same table over the last three says which conclusions one evaluation's luck could have made, and over the
  # last ten (the evaluation protocol's score, the paper's) how the whole of learning ranks them.
  local last
  for last in "3 evaluations (80k, 90k and 100k steps)" "10 evaluations (10k to 100k steps: the protocol's score)"; do
    echo "### Mean return over the last $last, and its IQM and mean"
    analysis table "${runs[@]}" --labels folder --transpose --last "${last%% *}" "${reference_ranges[@]}" \
        "${improvements[@]}"
  done
  echo "### How the rule for b2pd_sac's default reads the runs so far"
  python "$here/choose_default.py" "${runs[@]}" "${reference_ranges[@]}"
  # Runs of one seed share their first steps whatever the agent: each b2pd agent and each of its ablations
  # (stage2_100k/<task>/<agent>_<ablation>, td3_delay1 with TD3's) against its backbone, seed by seed.
  local backbone
  for backbone in sac td3; do
    echo "### Return at 100k steps minus ${backbone}'s on the same seed"
    mapfile -t pair_runs < <(printf '%s\n' "${runs[@]}" | grep -E "/(b2pd_)?$backbone\$"
                             [ -d "$S" ] && find "$S" -mindepth 2 -maxdepth 2 -type d -name "*${backbone}_*" | sort)
    analysis table "${pair_runs[@]}" --labels folder --transpose --last 1 --paired-with "$backbone"
  done
  # b2pd_td3 updates at d = 1: against td3_delay1 only B2PD differs.
  if compgen -G "$S/*/td3_delay1" > /dev/null; then
    echo "### Return at 100k steps minus td3_delay1's on the same seed"
    mapfile -t pair_runs < <(printf '%s\n' "${runs[@]}" | grep -E "/b2pd_td3\$"
                             find "$S" -mindepth 2 -maxdepth 2 -type d \( -name td3_delay1 -o -name 'b2pd_td3_*' \) | sort)
    analysis table "${pair_runs[@]}" --labels folder --transpose --last 1 --paired-with td3_delay1
  fi
  for task in halfcheetah hopper; do
    mapfile -t task_runs < <(printf '%s\n' "${runs[@]}" | grep "/$task/"; [ -d "$S/$task" ] && echo "$S/$task")
    echo "### $task: diagnostics, averaged over the updates between 95k and 100k steps"
    analysis table "${task_runs[@]}" --labels folder --last 1 --decimals 2 \
        --column "$state_diagnostics"
    figure b2pd-diagnostics "${task_runs[@]}" --labels folder --out "$here/figures/100k"
  done
  figure curves "${runs[@]}" --labels folder --out "$here/figures/100k"
}

stage3() {
  # DrQ-v2 has no temperature (its exploration std follows a schedule): alpha leaves the list wherever it is.
  toy_tables_30k "$(tr , '\n' <<<"$toy_diagnostics" | grep -vx alpha | paste -sd , -),zeta_mean,distill_loss" ""
  # Where the default falls behind DrQ-v2 (15k to 20k frames), and whether an ablation does.
  local frames
  for frames in 15000 20000; do
    echo "### Return at ${frames%000}k frames"
    analysis table "$S" --labels folder --transpose --last 1 --until "$frames" --no-aggregates
  done
  # The same seed gives every configuration the same first 10k frames: differences seed by seed.
  local reference
  for reference in drqv2 b2pd_drqv2; do
    echo "### Return at 30k frames minus ${reference}'s on the same seed"
    analysis table "$S" --labels folder --transpose --last 1 --paired-with "$reference"
  done
  figure curves "$S" --labels folder --out "$here/figures/pixels"
  figure b2pd-diagnostics "$S" --labels folder --out "$here/figures/pixels"
  figure toy-heatmap "$S" --labels folder --checkpoints 30000 --out "$here/figures/pixels"
}

case "$stage" in
  1) stage1 ;;
  1_100k) stage1_100k ;;
  2) stage2 ;;
  2_100k) stage2_100k ;;
  3) stage3 ;;
  *) echo "report.sh: no stage $stage (1, 1_100k, 2, 2_100k or 3)" >&2; exit 2 ;;
esac
