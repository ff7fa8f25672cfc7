# B2PD on RAD: RAD (cfgs/agent/rad.yaml, unchanged) plus the B2PD
# component, whose options and the paper's defaults are declared in pixel_b2pd/options.py (B2PDOptions).
defaults:
  - rad
  - /schema/b2pd@b2pd
  - _self_
name: b2pd_rad
b2pd:
  distill: rkl              # KL(pi || N(anchor, anchor_std^2)), policy first as the paper writes it: stage 1's best (docs/results/b2pd_study.md)
