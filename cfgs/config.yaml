# pixel_b2pd: one run = one (task, agent, obs, seed).
#   python train.py task=walker_walk agent=drqv2 obs=pixels seed=1
# Every option, with its meaning, default and range, is declared once in pixel_b2pd/options.py (RunOptions
# for the options below the defaults list); `python -m pixel_b2pd.provenance OVERRIDES` shows where each
# value of a run comes from.
defaults:
  - schema/run@_here_
  - task: walker_walk
  - agent: b2pd_drqv2
  - obs: pixels
  - _self_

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
