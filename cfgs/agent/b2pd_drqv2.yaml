# B2PD on DrQ-v2: DrQ-v2 (cfgs/agent/drqv2.yaml, unchanged) plus the B2PD
# component, whose options and the paper's defaults are declared in pixel_b2pd/options.py (B2PDOptions).
# The distillation loss follows the paper's finding for deterministic backbones
# ("MSE ... under the B2PD (TD3) setting"): mse.
defaults:
  - drqv2
  - /schema/b2pd@b2pd
  - _self_
name: b2pd_drqv2
b2pd:
  distill: mse
  # The advantage normalised over the states whose anchor wins, not the paper's batch mean: stage 3 of
  # docs/results/b2pd_study.md (toy task from pixels), above the paper's zeta on 4 of 4 seeds.
  zeta_norm: positive
