# B2PD on SAC: SAC (cfgs/agent/sac.yaml, unchanged) plus the B2PD component (cfgs/agent_base/b2pd.yaml).
defaults:
  - sac
  - /agent_base/b2pd@b2pd
  - _self_
name: b2pd_sac
b2pd:
  distill: rkl              # KL(pi || N(anchor, anchor_std^2)), policy first as the paper writes it: stage 1's best (docs/results/b2pd_study.md)
