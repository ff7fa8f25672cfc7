# B2PD on SAC: SAC (cfgs/agent/sac.yaml, unchanged) plus the B2PD component (cfgs/agent_base/b2pd.yaml).
defaults:
  - sac
  - /agent_base/b2pd@b2pd
  - _self_
name: b2pd_sac
b2pd:
  distill: nll              # the paper's finding for Gaussian policies: "using KL divergence ... leads to a significant performance gain"
