task:
  name: hopper  # cfgs/task/hopper.yaml
  suite: mujoco  # cfgs/task_base/mujoco.yaml
  num_train_frames: 2000000  # cfgs/task_base/mujoco.yaml
  stddev_schedule: linear(1.0,0.1,500000)  # cfgs/task_base/mujoco.yaml
  tuned: {}
agent:
  _target_: pixel_b2pd.agents.sac.SACAgent  # cfgs/agent/sac.yaml
  name: b2pd_sac  # cfgs/agent/b2pd_sac.yaml
  backbone: sac  # cfgs/agent/sac.yaml
  lr: 0.0003  # cfgs/agent/sac.yaml
  actor_lr: null  # pixel_b2pd/options.py (SACOptions)
  critic_lr: null  # pixel_b2pd/options.py (SACOptions)
  adam_betas:
  - 0.9
  - 0.999
  feature_dim: null  # tuned: agent.run_defaults_state.feature_dim (cfgs/agent/sac.yaml)
  hidden_dim: 256  # cfgs/agent/sac.yaml
  num_critics: 2  # pixel_b2pd/options.py (SACOptions)
  trunk_tanh: true  # pixel_b2pd/options.py (SACOptions)
  encoder_centre: true  # pixel_b2pd/options.py (SACOptions)
  conv_init: orthogonal  # pixel_b2pd/options.py (SACOptions)
  critic_target_tau: 0.005  # cfgs/agent/sac.yaml
  update_every_steps: 1  # cfgs/agent/sac.yaml
  actor_update_every: 1  # cfgs/agent/sac.yaml
  target_update_every: 1  # cfgs/agent/sac.yaml
  num_expl_steps: 5000  # cfgs/agent/sac.yaml
  augmentation: shift  # cfgs/agent/sac.yaml
  b2pd:
    distill: kl_sg  # command line
    xi: 0.1  # pixel_b2pd/options.py (B2PDOptions)
    kl_weight: 0.5  # pixel_b2pd/options.py (B2PDOptions)
    kl_reduction: mean  # pixel_b2pd/options.py (B2PDOptions)
    q_normalize: true  # pixel_b2pd/options.py (B2PDOptions)
    num_candidates: 10  # pixel_b2pd/options.py (B2PDOptions)
    latent_clip: null  # pixel_b2pd/options.py (B2PDOptions)
    eta: 1.0  # pixel_b2pd/options.py (B2PDOptions)
    zeta_eps: 1.0e-06  # pixel_b2pd/options.py (B2PDOptions)
    zeta_norm: batch  # pixel_b2pd/options.py (B2PDOptions)
    policy_action: sample  # pixel_b2pd/options.py (B2PDOptions)
    anchor_std: 0.5  # pixel_b2pd/options.py (B2PDOptions)
    anchor_eps: 0.001  # pixel_b2pd/options.py (B2PDOptions)
    target_noise: sda  # pixel_b2pd/options.py (B2PDOptions)
    target_noise_std: 0.2  # pixel_b2pd/options.py (B2PDOptions)
    target_noise_clip: 0.5  # pixel_b2pd/options.py (B2PDOptions)
    target_noise_decay_steps: 500000  # pixel_b2pd/options.py (B2PDOptions)
    prior_state_noise: 0.0  # pixel_b2pd/options.py (B2PDOptions)
    prior_action_noise: 0.0  # pixel_b2pd/options.py (B2PDOptions)
    prior_updates_encoder: false  # pixel_b2pd/options.py (B2PDOptions)
    hidden_dim: 256  # pixel_b2pd/options.py (B2PDOptions)
    lr: 0.0003  # pixel_b2pd/options.py (B2PDOptions)
    seed: 1  # pixel_b2pd/options.py (B2PDOptions)
  bac: null  # pixel_b2pd/options.py (SACOptions)
  icm: null  # pixel_b2pd/options.py (SACOptions)
  nnac: null  # pixel_b2pd/options.py (SACOptions)
  alh: null  # pixel_b2pd/options.py (SACOptions)
  run_defaults:
    batch_size: 256  # cfgs/agent/sac.yaml
    nstep: 1  # cfgs/agent/sac.yaml
    discount: 0.99  # cfgs/agent/sac.yaml
    num_seed_frames: 5000  # cfgs/agent/sac.yaml
    replay_capacity: 1000000  # cfgs/agent/sac.yaml
  run_defaults_pixels:
    feature_dim: 50  # cfgs/agent/sac.yaml
    action_repeat: 2  # cfgs/agent/sac.yaml
  run_defaults_state:
    feature_dim: null  # cfgs/agent/sac.yaml
  init_temperature: 1.0  # cfgs/agent/sac.yaml
  learn_temperature: true  # cfgs/agent/sac.yaml
  target_entropy: null  # pixel_b2pd/options.py (SACOptions)
  alpha_lr: 0.0003  # cfgs/agent/sac.yaml
  alpha_betas:
  - 0.9
  - 0.999
  log_std_bounds:
  - -5.0
  - 2.0
obs:
  type: state  # cfgs/obs/state.yaml
  run_defaults:
    frame_stack: 1  # cfgs/obs/state.yaml
    image_size: 84  # cfgs/obs/state.yaml
    render_size: 84  # cfgs/obs/state.yaml
    action_repeat: 1  # cfgs/obs/state.yaml
seed: 1  # command line
device: auto  # pixel_b2pd/options.py (RunOptions)
torch_threads: 1  # command line
precision: fp32  # command line
channels_last: true  # pixel_b2pd/options.py (RunOptions)
adam_impl: fused  # pixel_b2pd/options.py (RunOptions)
action_repeat: 1  # tuned: obs.run_defaults.action_repeat (cfgs/obs/state.yaml)
frame_stack: 1  # tuned: obs.run_defaults.frame_stack (cfgs/obs/state.yaml)
image_size: 84  # tuned: obs.run_defaults.image_size (cfgs/obs/state.yaml)
render_size: 84  # tuned: obs.run_defaults.render_size (cfgs/obs/state.yaml)
batch_size: 256  # tuned: agent.run_defaults.batch_size (cfgs/agent/sac.yaml)
nstep: 1  # tuned: agent.run_defaults.nstep (cfgs/agent/sac.yaml)
discount: 0.99  # tuned: agent.run_defaults.discount (cfgs/agent/sac.yaml)
num_seed_frames: 5000  # tuned: agent.run_defaults.num_seed_frames (cfgs/agent/sac.yaml)
num_train_frames: 100000  # command line
replay_capacity: 1000000  # tuned: agent.run_defaults.replay_capacity (cfgs/agent/sac.yaml)
max_episode_frames: null  # pixel_b2pd/options.py (RunOptions)
eval_every_frames: 10000  # command line
num_eval_episodes: 10  # command line
save_video: false  # pixel_b2pd/options.py (RunOptions)
q_bias: true  # pixel_b2pd/options.py (RunOptions)
q_bias_tail_weight: 0.05  # pixel_b2pd/options.py (RunOptions)
trajectory_checkpoints: []  # pixel_b2pd/options.py (RunOptions)
trajectory_episodes: 100  # pixel_b2pd/options.py (RunOptions)
trajectory_policy: explore  # pixel_b2pd/options.py (RunOptions)
video_dir: video  # pixel_b2pd/options.py (RunOptions)
video_size: 256  # pixel_b2pd/options.py (RunOptions)
snapshot_every_frames: 10000  # pixel_b2pd/options.py (RunOptions)
resume: auto  # command line
on_nonfinite: stop  # pixel_b2pd/options.py (RunOptions)
use_tb: false  # command line
progress_bar: false  # command line
