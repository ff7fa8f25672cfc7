task:
  suite: mujoco
  num_train_frames: 2000000
  stddev_schedule: linear(1.0,0.1,500000)
  name: inverted_double_pendulum
agent:
  _target_: pixel_b2pd.agents.sac.SACAgent
  name: b2pd_sac
  backbone: sac
  lr: 0.0003
  feature_dim: null
  hidden_dim: 256
  critic_target_tau: 0.005
  update_every_steps: 1
  actor_update_every: 1
  target_update_every: 1
  num_expl_steps: 5000
  augmentation: shift
  init_temperature: 1.0
  learn_temperature: true
  alpha_lr: 0.0003
  log_std_bounds:
  - -5
  - 2
  run_defaults:
    batch_size: 256
    nstep: 1
    discount: 0.99
    num_seed_frames: 5000
    replay_capacity: 1000000
  run_defaults_pixels:
    feature_dim: 50
    action_repeat: 2
  run_defaults_state:
    feature_dim: null
  b2pd:
    xi: 0.1
    kl_weight: 0.5
    kl_reduction: mean
    q_normalize: true
    num_candidates: 10
    latent_clip: null
    eta: 1.0
    zeta_eps: 1.0e-06
    zeta_norm: batch
    policy_action: sample
    distill: rkl
    anchor_std: 0.5
    anchor_eps: 0.001
    target_noise: sda
    target_noise_std: 0.2
    target_noise_clip: 0.5
    target_noise_decay_steps: 500000
    prior_state_noise: 0.0
    prior_action_noise: 0.0
    prior_updates_encoder: false
    hidden_dim: 256
    lr: 0.0003
    seed: 1
obs:
  type: state
  run_defaults:
    frame_stack: 1
    image_size: 84
    render_size: 84
    action_repeat: 1
seed: 1
device: auto
torch_threads: 1
precision: fp32
channels_last: true
adam_impl: fused
action_repeat: 1
frame_stack: 1
image_size: 84
render_size: 84
batch_size: 256
nstep: 1
discount: 0.99
num_seed_frames: 5000
num_train_frames: 50000
replay_capacity: 1000000
max_episode_frames: null
eval_every_frames: 5000
num_eval_episodes: 10
save_video: false
q_bias: true
q_bias_tail_weight: 0.05
trajectory_checkpoints: []
trajectory_episodes: 100
trajectory_policy: explore
video_dir: video
video_size: 256
snapshot_every_frames: 10000
resume: auto
on_nonfinite: stop
use_tb: false
progress_bar: false
