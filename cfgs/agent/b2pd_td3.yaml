# B2PD on TD3: TD3 (cfgs/agent/td3.yaml) plus the B2PD
# component, whose options and the paper's defaults are declared in pixel_b2pd/options.py (B2PDOptions).
# TD3 predicts no std, so its own target policy smoothing stays and SDA adds nothing (docs/algorithm.md, "SDA").
defaults:
  - td3
  - /schema/b2pd@b2pd
  - _self_
name: b2pd_td3
actor_update_every: 1       # d = 1: B2PD (TD3) "updates the policy at every iteration" (paper, Runtime Analysis)
target_update_every: 1      # and the targets with it (Algorithm 1)
b2pd:
  distill: mse              # the paper's finding for deterministic backbones ("MSE ... under the B2PD (TD3) setting")
