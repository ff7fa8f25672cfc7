# B2PD on SAC: SAC (cfgs/agent/sac.yaml, unchanged) plus the B2PD
# component, whose options and the paper's defaults are declared in pixel_b2pd/options.py (B2PDOptions).
defaults:
  - sac
  - /schema/b2pd@b2pd
  - _self_
name: b2pd_sac
b2pd:
  distill: rkl              # KL(pi || N(anchor, anchor_std^2)), policy first as the paper writes it: stage 1's best (docs/results/b2pd_study.md)
