task:
  suite: mujoco  # cfgs/task_base/mujoco.yaml
  num_train_frames: 2000000  # cfgs/task_base/mujoco.yaml
  stddev_schedule: linear(1.0,0.1,500000)  # cfgs/task_base/mujoco.yaml
  name: hopper  # cfgs/task/hopper.yaml
agent:
  _target_: pixel_b2pd.agents.sac.SACAgent  # cfgs/agent/sac.yaml
  name: sac  # cfgs/agent/sac.yaml
  backbone: sac  # cfgs/agent/sac.yaml
  lr: 0.0003  # cfgs/agent/sac.yaml
  feature_dim: null  # tuned: agent.run_defaults_state.feature_dim (cfgs/agent/sac.yaml)
  hidden_dim: 256  # cfgs/agent/sac.yaml
  critic_target_tau: 0.005  # cfgs/agent/sac.yaml
  update_every_steps: 1  # cfgs/agent/sac.yaml
  actor_update_every: 1  # cfgs/agent/sac.yaml
  target_update_every: 1  # cfgs/agent/sac.yaml
  num_expl_steps: 5000  # cfgs/agent/sac.yaml
  augmentation: shift  # cfgs/agent/sac.yaml
  init_temperature: 1.0  # cfgs/agent/sac.yaml
  learn_temperature: true  # cfgs/agent/sac.yaml
  alpha_lr: 0.0003  # cfgs/agent/sac.yaml
  log_std_bounds:
  - -5
  - 2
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
obs:
  type: state  # cfgs/obs/state.yaml
  run_defaults:
    frame_stack: 1  # cfgs/obs/state.yaml
    image_size: 84  # cfgs/obs/state.yaml
    render_size: 84  # cfgs/obs/state.yaml
    action_repeat: 1  # cfgs/obs/state.yaml
seed: 2  # command line
device: auto  # cfgs/config.yaml
torch_threads: 1  # command line
precision: fp32  # command line
channels_last: true  # cfgs/config.yaml
adam_impl: fused  # cfgs/config.yaml
action_repeat: 1  # tuned: obs.run_defaults.action_repeat (cfgs/obs/state.yaml)
frame_stack: 1  # tuned: obs.run_defaults.frame_stack (cfgs/obs/state.yaml)
image_size: 84  # tuned: obs.run_defaults.image_size (cfgs/obs/state.yaml)
render_size: 84  # tuned: obs.run_defaults.render_size (cfgs/obs/state.yaml)
batch_size: 256  # tuned: agent.run_defaults.batch_size (cfgs/agent/sac.yaml)
nstep: 1  # tuned: agent.run_defaults.nstep (cfgs/agent/sac.yaml)
discount: 0.99  # tuned: agent.run_defaults.discount (cfgs/agent/sac.yaml)
num_seed_frames: 5000  # tuned: agent.run_defaults.num_seed_frames (cfgs/agent/sac.yaml)
num_train_frames: 50000  # command line
replay_capacity: 1000000  # tuned: agent.run_defaults.replay_capacity (cfgs/agent/sac.yaml)
max_episode_frames: null  # cfgs/config.yaml
eval_every_frames: 5000  # command line
num_eval_episodes: 10  # command line
save_video: false  # cfgs/config.yaml
q_bias: true  # cfgs/config.yaml
q_bias_tail_weight: 0.05  # cfgs/config.yaml
trajectory_checkpoints: []  # cfgs/config.yaml
trajectory_episodes: 100  # cfgs/config.yaml
trajectory_policy: explore  # cfgs/config.yaml
video_dir: video  # cfgs/config.yaml
video_size: 256  # cfgs/config.yaml
snapshot_every_frames: 10000  # cfgs/config.yaml
resume: auto  # command line
on_nonfinite: stop  # cfgs/config.yaml
use_tb: false  # command line
progress_bar: false  # command line
