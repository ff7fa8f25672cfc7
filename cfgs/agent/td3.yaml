# TD3 (Fujimoto et al. 2018, "Addressing Function Approximation Error in Actor-Critic Methods").
# Defaults are those of the authors' current code (sfujim/TD3 main.py and TD3.py: 256x256 MLPs, Adam
# lr 3e-4, batch 256), which replaced the paper's 400x300 / lr 1e-3 / batch 100. One departure, as the
# issue asks and so that SAC and TD3 start alike: 5,000 random steps instead of sfujim's start_timesteps=25e3.
# Pixels: the same agent reads DrQ-v2's conv encoder through a Linear-LayerNorm-Tanh trunk (feature_dim 50)
# and random shifts; nothing else changes.
defaults:
  - /schema/agent/TD3Options@_here_   # what each option means, and its range: pixel_b2pd/options.py
  - _self_
_target_: pixel_b2pd.agents.td3.TD3Agent
name: td3
backbone: td3
lr: 3e-4                        # sfujim/TD3 TD3.py Adam(lr=3e-4), actor and critic
feature_dim: ${tuned:feature_dim}   # run_defaults_pixels / run_defaults_state below
hidden_dim: 256                 # sfujim/TD3 TD3.py
critic_target_tau: 0.005        # --tau; also the target actor's rate
update_every_steps: 1           # one critic update per environment step
actor_update_every: 2           # --policy_freq (d); b2pd_td3 sets 1
target_update_every: 2          # the targets move with the delayed actor update (TD3 Algorithm 1)
num_expl_steps: 5000            # uniform random actions, in agent steps (sfujim: 25e3; see above)
augmentation: shift             # pixels: DrQ-v2's random shift; ignored for obs=state
expl_noise: 0.1                 # --expl_noise, std of the Gaussian exploration noise
policy_noise: 0.2               # --policy_noise, target policy smoothing std
noise_clip: 0.5                 # --noise_clip

run_defaults:
  batch_size: 256               # --batch_size
  nstep: 1
  discount: 0.99                # --discount
  num_seed_frames: ${steps_to_frames:${agent.num_expl_steps}}   # training starts after the random phase
  replay_capacity: 1000000      # sfujim/TD3 utils.ReplayBuffer max_size=1e6
run_defaults_pixels:
  feature_dim: 50               # DrQ-v2's trunk
  action_repeat: 2              # DrQ-v2's DMC convention
run_defaults_state:
  feature_dim: null             # the MLPs read the state directly
