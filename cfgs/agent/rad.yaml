# RAD (Laskin et al. 2020, "Reinforcement Learning with Augmented Data"): SAC on randomly cropped pixels.
# Sources, in order of precedence: the published runs' command (MishaLaskin/rad README.md and
# scripts/run.sh: --pre_transform_image_size 100 --image_size 84 --data_augs crop --critic_lr 1e-3
# --actor_lr 1e-3 --batch_size 128 --action_repeat 8 for cartpole), then train.py's argparse defaults
# and curl_sac.py / encoder.py (RadSacAgent, PixelEncoder), then the paper's appendix table of DMC
# settings for what the code leaves per task (learning rate 2e-4 on cheetah_run, action repeat per task:
# in the cfgs/task yamls' tuned.pixels.rad blocks, and by domain for DMC tasks without one, config.py
# RAD_ACTION_REPEAT). obs=state is SAC with these settings and no augmentation.
defaults:
  - /schema/agent/RADOptions@_here_   # what each option means, and its range: pixel_b2pd/options.py
  - _self_
_target_: pixel_b2pd.agents.rad.RADAgent
name: rad
backbone: rad
lr: ${tuned:lr}                 # --actor_lr, --critic_lr (the encoder trains with the critic's optimiser)
feature_dim: ${tuned:feature_dim}   # --encoder_feature_dim 50: PixelEncoder's fc + LayerNorm
hidden_dim: 1024                # --hidden_dim
critic_target_tau: 0.01         # --critic_tau (the target Q heads)
encoder_target_tau: 0.05        # --encoder_tau (the target conv stack and the critic's fc + LayerNorm)
update_every_steps: 1           # one update per agent step after --init_steps
actor_update_every: 2           # --actor_update_freq (the temperature is updated with the actor)
target_update_every: 2          # --critic_target_update_freq
num_expl_steps: 1000            # --init_steps, uniform random actions, in agent steps
augmentation: crop              # --data_augs crop; chain others with '-', e.g. crop-flip (pixel_b2pd/augment.py)
trunk_tanh: false               # PixelEncoder(output_logits=True): fc + LayerNorm, no tanh
encoder_centre: false           # PixelEncoder.forward_conv: obs / 255, no -0.5
conv_init: delta_orthogonal     # curl_sac.weight_init
adam_betas: [0.9, 0.999]        # --actor_beta, --critic_beta 0.9
init_temperature: 0.1           # --init_temperature
learn_temperature: true         # RadSacAgent learns log_alpha
alpha_lr: 1e-4                  # --alpha_lr
alpha_betas: [0.5, 0.999]       # --alpha_beta 0.5
log_std_bounds: [-10, 2]        # --actor_log_std_min, --actor_log_std_max (tanh-rescaled, curl_sac.Actor)
# target_entropy defaults to -|A| (curl_sac.RadSacAgent)

run_defaults:
  lr: 1e-3                      # README / scripts/run.sh; 2e-4 on cheetah_run (task yaml)
  batch_size: 128               # README / scripts/run.sh and the paper's table (train.py's default is 32)
  nstep: 1
  discount: 0.99                # --discount
  num_seed_frames: ${steps_to_frames:${agent.num_expl_steps}}   # updates start after --init_steps
  replay_capacity: 100000       # --replay_buffer_capacity
run_defaults_pixels:
  feature_dim: 50               # --encoder_feature_dim
  action_repeat: 4              # the paper's table: 4 unless the task says otherwise
  render_size: 100              # --pre_transform_image_size; the encoder reads image_size (84) crops
run_defaults_state:
  feature_dim: null             # IdentityEncoder: the MLPs read the state directly
