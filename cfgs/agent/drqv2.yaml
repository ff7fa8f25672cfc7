# DrQ-v2 (Yarats et al. 2021, "Mastering Visual Continuous Control: Improved
# Data-Augmented Reinforcement Learning"). Every default below is the one in
# facebookresearch/drqv2 cfgs/config.yaml unless a comment says otherwise.
defaults:
  - /schema/agent/DrQV2Options@_here_   # what each option means, and its range: pixel_b2pd/options.py
  - _self_
_target_: pixel_b2pd.agents.drqv2.DrQV2Agent
name: drqv2
backbone: drqv2
lr: 1e-4
feature_dim: 50
hidden_dim: 1024
critic_target_tau: 0.01
update_every_steps: 2
actor_update_every: 1                         # in updates: DrQ-v2 updates actor and target every update
target_update_every: 1
num_expl_steps: 2000                          # uniform random actions, in agent steps
stddev_schedule: ${task.stddev_schedule}      # per-task difficulty (cfgs/task_base)
stddev_clip: 0.3
augmentation: shift                           # RandomShiftsAug(pad=4); ignored for obs=state

run_defaults:
  batch_size: 256
  nstep: 3
  discount: 0.99
  action_repeat: 2
  num_seed_frames: 4000
  replay_capacity: 1000000
