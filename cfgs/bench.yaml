# python -m pixel_b2pd.bench task=walker_walk agent=drqv2 batch_size=256 [bench.updates=50]
# Phases and fields: pixel_b2pd/bench/measure.py; sweeps, tables and plots: docs/performance.md, "Benchmark".
defaults:
  - config
  - _self_

use_tb: false
progress_bar: false
bench:
  seed_frames: 1000     # timed seed-phase frames (uniform actions); they also fill the replay
  replay_fill: 0        # then grow the replay to this many agent steps (repeating the seed phase's episodes)
  warmup_updates: 2     # untimed, so that one-off allocations are not counted
  updates: 20           # timed agent.update calls (>= 20 for the mean and median)
  flop_updates: 2       # then count the FLOPs of this many updates (update_gflop; 0: skip, null field)
  train_steps: 40       # timed agent steps of the full loop: act, update every update_every_steps, env step, store
  eval_episodes: 1      # timed evaluation episodes (deterministic policy)
  video: false          # also time one evaluation episode that records a video, and its encoding
  output: null          # also append the JSON line to this file
  tag: null             # a label copied into the line (the sweep command sets it to the swept overrides)

hydra:
  run:
    dir: ${oc.env:TMPDIR,/tmp}/pixel_b2pd_bench/${now:%Y%m%d-%H%M%S-%f}
  output_subdir: null
