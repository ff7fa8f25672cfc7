# python -m pixel_b2pd.bench task=walker_walk agent=drqv2 batch_size=256 [bench.updates=50]
# Phases and fields: pixel_b2pd/bench/measure.py; sweeps, tables and plots: docs/performance.md, "Benchmark".
defaults:
  - config
  - schema/bench@_here_   # BenchOptions: a run's options and the benchmark's (pixel_b2pd/options.py)
  - _self_

use_tb: false
progress_bar: false
hydra:
  run:
    dir: ${oc.env:TMPDIR,/tmp}/pixel_b2pd_bench/${now:%Y%m%d-%H%M%S-%f}
  output_subdir: null
