# pixel_b2pd: one run = one (task, agent, obs, seed).
#   python train.py task=walker_walk agent=drqv2 obs=pixels seed=1
defaults:
  - task: walker_walk
  - agent: b2pd_drqv2
  - obs: pixels
  - _self_

seed: 1
device: auto          # auto = cuda when available, else cpu
# PyTorch threads. auto: cores // hydra.launcher.n_jobs under hydra/launcher=joblib (jobs share the
# machine), hydra.launcher.cpus_per_task under the submitit launchers, else PyTorch's default.
torch_threads: auto
# How the update is computed (docs/performance.md); none of these changes what the agent computes beyond rounding.
# precision: bf16 runs convolutions and linear layers in bfloat16 under torch.autocast (parameters, optimiser
# state, losses and TD targets stay float32); auto = bf16 where the device multiplies bfloat16 natively
# (CUDA with bf16 support, CPUs with AMX or AVX512-BF16), else fp32.
precision: auto       # auto | fp32 | bf16
channels_last: true   # NHWC convolutions (pixels), oneDNN's and cuDNN's fastest layout
adam_impl: fused      # fused | foreach | for_loop (torch.optim.Adam's implementations; the same update up to rounding)

# Run settings. ${tuned:KEY} is the value the agent's reference uses for this
# task and observation mode (lookup order in pixel_b2pd/config.py, `tuned`);
# any of them can be set on the command line, e.g. batch_size=128.
action_repeat: ${tuned:action_repeat}
frame_stack: ${tuned:frame_stack}
image_size: ${tuned:image_size}       # what the agent sees (pixels)
render_size: ${tuned:render_size}     # what the env renders (RAD renders larger and crops)
batch_size: ${tuned:batch_size}
nstep: ${tuned:nstep}
discount: ${tuned:discount}
num_seed_frames: ${tuned:num_seed_frames}
num_train_frames: ${tuned:num_train_frames}
replay_capacity: ${tuned:replay_capacity}   # agent steps kept in replay
max_episode_frames: null   # end episodes sooner than the task's own time limit (a truncation); for quick tests

# Evaluation (counters are environment frames = agent steps * action_repeat)
eval_every_frames: 10000
num_eval_episodes: 10
save_video: false
# The critic's bias at evaluation (eval.csv: q_estimate, q_true_return, q_bias, q_pairs): min(Q1, Q2) at the
# visited state-action pairs against the discounted return that followed them. Pairs of a time-limited
# episode whose unseen future weighs more than q_bias_tail_weight (gamma^steps_left) are left out.
q_bias: true
q_bias_tail_weight: 0.05
# The toy figure (python -m pixel_b2pd.analysis toy-heatmap): at each of these frames, run
# trajectory_episodes episodes of the current policy (trajectory_policy: explore = sampling its actions as
# in training, eval = its mean action) and save their states to <run dir>/trajectories/frame_<frame>.npz.
# The paper's: trajectory_checkpoints=[30000,50000,100000,150000,200000] (obs=state).
trajectory_checkpoints: []
trajectory_episodes: 100
trajectory_policy: explore
video_dir: video      # one folder per run below it
video_size: 256

# Snapshots and resume (docs/robustness.md)
snapshot_every_frames: 10000   # taken at the first episode end past each multiple
# null: a new run (a submitit job requeued after preemption resumes its own snapshot by itself);
# auto: continue this run directory's snapshot if it has one, else start it;
# <run dir>: continue that run, e.g. resume=runs/2026.12.13/101500_walker_walk_drqv2_pixels_s1
resume: null
on_nonfinite: stop    # a NaN/inf loss or parameter: stop (keeping the last good snapshot) or skip the update

# Logging
use_tb: true
progress_bar: true

hydra:
  run:
    dir: ${run_dir:runs/${now:%Y.%m.%d}/${now:%H%M%S}_${task.name}_${agent.name}_${obs.type}_s${seed}}
  sweep:
    dir: multirun/${now:%Y.%m.%d}/${now:%H%M%S}
    # <task>/<agent>_<obs>[,<option>=<value>...]/s<seed>: the options this sweep varies, other than
    # exclude_keys below, name their own folders (agent.b2pd.xi=0,0.1 -> b2pd_drqv2_pixels,agent.b2pd.xi=0 and ...=0.1).
    subdir: ${task.name}/${agent.name}_${obs.type}${sweep_variant:}/s${seed}
  job:
    chdir: false
    config:
      override_dirname:
        # Options that name the run (already in the path) or do not change what it learns.
        exclude_keys: [task, agent, obs, seed, device, torch_threads, channels_last, adam_impl, progress_bar, use_tb,
                       save_video, video_dir, video_size, snapshot_every_frames, resume]
