# SAC (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications", arXiv:1812.05905) with
# an auto-tuned temperature. State defaults are the usual ones of SB3's SAC (stable_baselines3/sac/sac.py)
# and CleanRL's sac_continuous_action.py, which agree except where a comment says which one is followed.
# Pixels: the same agent reads DrQ-v2's conv encoder through a Linear-LayerNorm-Tanh trunk (feature_dim 50)
# and random shifts; nothing else changes.
defaults:
  - /schema/agent/SACOptions@_here_   # what each option means, and its range: pixel_b2pd/options.py
  - _self_
_target_: pixel_b2pd.agents.sac.SACAgent
name: sac
backbone: sac
lr: 3e-4                        # SB3 learning_rate (actor and critic); Haarnoja et al. Table 1
feature_dim: ${tuned:feature_dim}   # run_defaults_pixels / run_defaults_state below
hidden_dim: 256                 # 256x256 MLPs: SB3 net_arch, CleanRL, Haarnoja et al. Table 1
critic_target_tau: 0.005        # SB3 tau, CleanRL tau
update_every_steps: 1           # SB3 train_freq=1, gradient_steps=1
actor_update_every: 1           # SB3 (CleanRL delays by 2 and makes 2 actor steps, the same count)
target_update_every: 1          # SB3 target_update_interval, CleanRL target_network_frequency
num_expl_steps: 5000            # uniform random actions, in agent steps: CleanRL learning_starts=5e3
augmentation: shift             # pixels: DrQ-v2's random shift; ignored for obs=state
init_temperature: 1.0           # SB3 ent_coef="auto" (initial 1.0); CleanRL log_alpha=0
learn_temperature: true         # SB3 ent_coef="auto", CleanRL autotune=True
alpha_lr: 3e-4                  # SB3 (one learning rate for all); CleanRL uses q_lr=1e-3
log_std_bounds: [-5, 2]         # tanh-rescaled as CleanRL (LOG_STD_MIN/MAX) and pytorch_sac; SB3 clamps to [-20, 2]
# target_entropy defaults to -|A| (SB3 target_entropy="auto", CleanRL, Haarnoja et al. 2018b)

run_defaults:
  batch_size: 256               # SB3, CleanRL
  nstep: 1
  discount: 0.99                # SB3 gamma, CleanRL gamma
  num_seed_frames: ${steps_to_frames:${agent.num_expl_steps}}   # no updates during the random phase (CleanRL)
  replay_capacity: 1000000      # SB3 buffer_size, CleanRL buffer_size
run_defaults_pixels:
  feature_dim: 50               # DrQ-v2's trunk
  action_repeat: 2              # DrQ-v2's DMC convention
run_defaults_state:
  feature_dim: null             # the MLPs read the state directly
