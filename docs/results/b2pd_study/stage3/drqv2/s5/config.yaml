task:
  name: toy  # cfgs/task/toy.yaml
  suite: toy  # cfgs/task/toy.yaml
  num_train_frames: 200000  # cfgs/task/toy.yaml
  stddev_schedule: linear(1.0,0.1,50000)  # cfgs/task/toy.yaml
  tuned: {}
agent:
  _target_: pixel_b2pd.agents.drqv2.DrQV2Agent  # cfgs/agent/drqv2.yaml
  name: drqv2  # cfgs/agent/drqv2.yaml
  backbone: drqv2  # cfgs/agent/drqv2.yaml
  lr: 0.0001  # cfgs/agent/drqv2.yaml
  actor_lr: null  # pixel_b2pd/options.py (DrQV2Options)
  critic_lr: null  # pixel_b2pd/options.py (DrQV2Options)
  adam_betas:
  - 0.9
  - 0.999
  feature_dim: 50  # cfgs/agent/drqv2.yaml
  hidden_dim: 1024  # cfgs/agent/drqv2.yaml
  num_critics: 2  # pixel_b2pd/options.py (DrQV2Options)
  trunk_tanh: true  # pixel_b2pd/options.py (DrQV2Options)
  encoder_centre: true  # pixel_b2pd/options.py (DrQV2Options)
  conv_init: orthogonal  # pixel_b2pd/options.py (DrQV2Options)
  critic_target_tau: 0.01  # cfgs/agent/drqv2.yaml
  update_every_steps: 2  # cfgs/agent/drqv2.yaml
  actor_update_every: 1  # cfgs/agent/drqv2.yaml
  target_update_every: 1  # cfgs/agent/drqv2.yaml
  num_expl_steps: 2000  # cfgs/agent/drqv2.yaml
  augmentation: shift  # cfgs/agent/drqv2.yaml
  b2pd: null  # pixel_b2pd/options.py (DrQV2Options)
  bac: null  # pixel_b2pd/options.py (DrQV2Options)
  icm: null  # pixel_b2pd/options.py (DrQV2Options)
  nnac: null  # pixel_b2pd/options.py (DrQV2Options)
  alh: null  # pixel_b2pd/options.py (DrQV2Options)
  run_defaults:
    batch_size: 256  # cfgs/agent/drqv2.yaml
    nstep: 3  # cfgs/agent/drqv2.yaml
    discount: 0.99  # cfgs/agent/drqv2.yaml
    action_repeat: 2  # cfgs/agent/drqv2.yaml
    num_seed_frames: 4000  # cfgs/agent/drqv2.yaml
    replay_capacity: 1000000  # cfgs/agent/drqv2.yaml
  run_defaults_pixels: {}
  run_defaults_state: {}
  stddev_schedule: linear(1.0,0.1,10000)  # command line
  stddev_clip: 0.3  # cfgs/agent/drqv2.yaml
obs:
  type: pixels  # cfgs/obs/pixels.yaml
  run_defaults:
    frame_stack: 3  # cfgs/obs/pixels.yaml
    image_size: 84  # cfgs/obs/pixels.yaml
    render_size: 32  # cfgs/obs/pixels.yaml
seed: 5  # command line
device: auto  # pixel_b2pd/options.py (RunOptions)
torch_threads: 1  # command line
precision: fp32  # command line
channels_last: true  # pixel_b2pd/options.py (RunOptions)
adam_impl: fused  # pixel_b2pd/options.py (RunOptions)
action_repeat: 2  # tuned: agent.run_defaults.action_repeat (cfgs/agent/drqv2.yaml)
frame_stack: 3  # tuned: obs.run_defaults.frame_stack (cfgs/obs/pixels.yaml)
image_size: 32  # command line
render_size: 32  # tuned: obs.run_defaults.render_size (cfgs/obs/pixels.yaml)
batch_size: 128  # command line
nstep: 3  # tuned: agent.run_defaults.nstep (cfgs/agent/drqv2.yaml)
discount: 0.99  # tuned: agent.run_defaults.discount (cfgs/agent/drqv2.yaml)
num_seed_frames: 4000  # tuned: agent.run_defaults.num_seed_frames (cfgs/agent/drqv2.yaml)
num_train_frames: 30000  # command line
replay_capacity: 1000000  # tuned: agent.run_defaults.replay_capacity (cfgs/agent/drqv2.yaml)
max_episode_frames: null  # pixel_b2pd/options.py (RunOptions)
eval_every_frames: 5000  # command line
num_eval_episodes: 10  # command line
save_video: false  # pixel_b2pd/options.py (RunOptions)
q_bias: true  # pixel_b2pd/options.py (RunOptions)
q_bias_tail_weight: 0.05  # pixel_b2pd/options.py (RunOptions)
trajectory_checkpoints:
- 30000
- 50000
- 100000
trajectory_episodes: 100  # command line
trajectory_policy: explore  # pixel_b2pd/options.py (RunOptions)
video_dir: video  # pixel_b2pd/options.py (RunOptions)
video_size: 256  # pixel_b2pd/options.py (RunOptions)
snapshot_every_frames: 10000  # pixel_b2pd/options.py (RunOptions)
resume: auto  # command line
on_nonfinite: stop  # pixel_b2pd/options.py (RunOptions)
use_tb: false  # command line
progress_bar: false  # command line
