# B2PD on RAD: RAD (cfgs/agent/rad.yaml, unchanged) plus the B2PD component (cfgs/agent_base/b2pd.yaml).
defaults:
  - rad
  - /agent_base/b2pd@b2pd
  - _self_
name: b2pd_rad
b2pd:
  distill: nll              # RAD is SAC: a Gaussian policy, so the paper's KL finding applies
