#!/usr/bin/env bash
# Stage 1 of the B2PD study (docs/results/b2pd_study.md): the toy task from states, 64-wide networks, fp32,
# two runs at a time on one thread each. Usage: bash stage1.sh OUT_DIR [FRAMES] [SEEDS...]
# Every line of CONFIGS is: a name, then the overrides that make it.
set -euo pipefail
out=${1:?usage: stage1.sh OUT_DIR [FRAMES] [SEEDS...]}
frames=${2:-30000}
shift $(( $# >= 2 ? 2 : $# ))
seeds=${*:-1 2 3}
common="task=toy obs=state torch_threads=1 precision=fp32 agent.hidden_dim=64 num_train_frames=$frames"
common+=" eval_every_frames=5000 num_eval_episodes=10 trajectory_checkpoints=[30000,50000,100000]"
common+=" trajectory_episodes=100 progress_bar=false use_tb=false"
fixed="agent.learn_temperature=false agent.init_temperature=0.05"
prior="agent.b2pd.latent_clip=null agent.b2pd.kl_reduction=mean agent.b2pd.kl_weight=0.5 agent.b2pd.q_normalize=true"
CONFIGS=(
  "sac                 agent=sac"
  "sac_fixed           agent=sac $fixed"
)
for distill in nll kl_sg rkl mse mse_sample; do
  CONFIGS+=("b2pd_${distill}_prior       agent=b2pd_sac agent.b2pd.distill=$distill $prior")
  CONFIGS+=("b2pd_${distill}_prior_fixed agent=b2pd_sac agent.b2pd.distill=$distill $prior $fixed")
  CONFIGS+=("b2pd_${distill}             agent=b2pd_sac agent.b2pd.distill=$distill")
done
cd "$(dirname "$0")/../../.."
mkdir -p "$out"
for seed in $seeds; do
  for config in "${CONFIGS[@]}"; do
    read -r name overrides <<<"$config"
    dir="$out/$name/s$seed"
    [ -f "$dir/eval.csv" ] && grep -q "^$frames," "$dir/eval.csv" && continue   # already done
    echo "python train.py $common seed=$seed $overrides hydra.run.dir=$dir > $out/$name.s$seed.log 2>&1"
  done
done | xargs -P 2 -I{} bash -c "{}"
