# B2PD on RAD: RAD (cfgs/agent/rad.yaml, unchanged) plus the B2PD component (cfgs/agent_base/b2pd.yaml).
defaults:
  - rad
  - /agent_base/b2pd@b2pd
  - _self_
name: b2pd_rad
b2pd:
  distill: rkl              # KL(pi || N(anchor, anchor_std^2)), policy first as the paper writes it: stage 1's best (docs/results/b2pd_study.md)
