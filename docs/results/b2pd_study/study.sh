#!/usr/bin/env bash
# Runs one stage of the B2PD study (docs/results/b2pd_study.md), two runs at a time on one thread each.
# Usage: bash study.sh STAGE_FILE OUT_DIR [SEEDS...]   (default seeds 1 2 3)
# STAGE_FILE: a line "common: <overrides of every run>", a line "frames: <num_train_frames>", then one line per
# configuration, "<name> <overrides>"; $VARIABLES defined by "set NAME <overrides>" lines expand in the later
# lines; '#' starts a comment. Runs go to OUT_DIR/<name>/s<seed> (a name may hold a '/', e.g. hopper/sac),
# their console output to OUT_DIR/<name>/s<seed>.log. A run whose eval.csv already reaches the budget is
# skipped and the others continue from their snapshots (resume=auto), so a stopped stage resumes by running
# the same command again, and raising "frames:" extends the finished runs.
# Environment: JOBS (runs at a time, default 2), MATCH (a glob; only configurations whose name matches run,
# default all), e.g. MATCH='hopper/*' JOBS=1 to keep one core free or to split a stage between two queues;
# DRY_RUN=1 prints each run's command instead of running it, and creates nothing; STATUS=1 prints, instead, each
# run's progress: name, seed, the last evaluation's frame and return, and done / partial / not started.
set -euo pipefail
stage=${1:?usage: study.sh STAGE_FILE OUT_DIR [SEEDS...]}
out=${2:?usage: study.sh STAGE_FILE OUT_DIR [SEEDS...]}
shift 2
seeds=${*:-1 2 3}
declare -A vars
common="" frames="" configs=()
while read -r first rest; do
  [[ -z "$first" || "$first" == \#* ]] && continue
  for name in "${!vars[@]}"; do rest=${rest//\$$name/${vars[$name]}}; done
  case "$first" in
    common:) common=$rest ;;
    frames:) frames=$rest ;;
    set) read -r name value <<<"$rest"; vars[$name]=$value ;;
    *) configs+=("$first $rest") ;;
  esac
done < "$stage"
[ -n "$frames" ] || { echo "$stage has no 'frames:' line" >&2; exit 2; }
cd "$(dirname "$0")/../../.."
for seed in $seeds; do
  for config in "${configs[@]}"; do
    read -r name overrides <<<"$config"
    [[ "$name" == ${MATCH:-*} ]] || continue
    dir="$out/$name/s$seed"
    # Finished: its evaluations reach the budget. The one test both for skipping a run and for its status.
    finished=""
    [ -f "$dir/eval.csv" ] && grep -q "^$frames," "$dir/eval.csv" && finished=1
    if [ -n "${STATUS:-}" ]; then
      if [ -f "$dir/eval.csv" ] && [ "$(wc -l < "$dir/eval.csv")" -gt 1 ]; then
        awk -F, -v run="$name s$seed" -v state="${finished:+done}" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "episode_reward") r = i }
          END { printf "%s %s %.1f %s\n", run, $1, $r, (state == "" ? "partial" : state) }' "$dir/eval.csv"
      else
        echo "$name s$seed - - not started"
      fi
      continue
    fi
    [ -n "$finished" ] && continue
    echo "mkdir -p $dir && python train.py $common num_train_frames=$frames seed=$seed $overrides resume=auto hydra.run.dir=$dir >> $dir.log 2>&1"
  done
# One command per line, its quotes left for bash to read: without -d, xargs would strip them itself.
done | if [ -n "${DRY_RUN:-}${STATUS:-}" ]; then cat; else xargs -d '\n' -P "${JOBS:-2}" -I{} bash -c "{}"; fi
