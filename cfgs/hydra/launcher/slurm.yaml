# Slurm through submitit: python train.py -m hydra/launcher=slurm task=walker_walk agent=drqv2 seed=1,2,3
# One Slurm job per run (a job array per sweep). Edit the resources below for your cluster, or set them on
# the command line, e.g. hydra.launcher.partition=gpu hydra.launcher.timeout_min=600.
# Every option: hydra_plugins/hydra_submitit_launcher/config.py (SlurmQueueConf) and `man sbatch`.
defaults:
  - submitit_slurm
  - _self_

partition: null          # EDIT: your GPU partition; null = the cluster's default partition
account: null            # EDIT if your cluster bills jobs to an account
qos: null
timeout_min: 1440        # EDIT: 24 h. DrQ-v2's published curves log 3-4 h per 1M frames on its GPU
                         # (the `hour` column of its curves CSVs); B2PD adds its CVAE, slower GPUs more.
max_num_timeout: 10      # requeues after reaching timeout_min (submitit's default 0 requeues only on
                         # preemption); each requeued job resumes its snapshot (docs/robustness.md)
gpus_per_node: 1         # one run per GPU; 0 for state runs on CPU nodes
cpus_per_task: 8         # also the job's torch threads (torch_threads=auto) and simulator workers
mem_gb: 64               # EDIT: a pixel run's replay needs ~21 KB per step: ~21 GB at replay_capacity=1M
nodes: 1
tasks_per_node: 1
array_parallelism: 64    # at most this many runs of the sweep at once
setup:                   # shell lines run in the job before train.py
  - export MUJOCO_GL=egl # render on the GPU; osmesa on nodes without EGL
