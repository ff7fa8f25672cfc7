# The B2PD component's options (pixel_b2pd/agents/b2pd.py::B2PD), shared by every cfgs/agent/b2pd_<backbone>.yaml,
# which includes it as its `b2pd:` block and sets what depends on the backbone (`distill`).
# Paper defaults (b2pd.tex, "Hyperparameters"): xi 0.1, H 10, eta 1.0.
xi: 0.1                   # weight of the Q-guided prior term (eq. CVAE); 0 = "w/o AVPD"
# The prior's loss: BCQ's weighting (KL averaged over latent dimensions, weight 0.5), the Q term normalised and
# unclipped latents. The ELBO's (sum, 1.0, false) and BCQ's clip (0.5) collapsed the prior: docs/results/b2pd_study.md.
kl_weight: 0.5            # the KL's weight (the paper's ELBO: 1.0)
kl_reduction: mean        # sum | mean: the prior's KL summed over latent dimensions (the ELBO's) or averaged (BCQ's)
q_normalize: true         # divide the Q term by the batch mean |Q| (TD3+BC); false = the paper's plain xi * Q
num_candidates: 10        # H, priors decoded per state (eq. optimal_a)
latent_clip: null         # null = unclipped z ~ N(0, I), as the paper samples; BCQ clips the candidates' latents to 0.5
eta: 1.0                  # distillation strength (eq. overall_eta_weight); 0 = "w/o BPPD"
zeta_eps: 1e-6            # c in eq. overall_eta_weight
zeta_norm: batch          # batch | positive: zeta's advantage divided by its mean over the batch (the paper's) or over the positive states
policy_action: sample     # sample | mean: a_pi of eq. overall_eta_weight, the actor loss's sample or the policy's mean action
distill: ???              # nll | kl_sg | rkl | mse | mse_sample (eq. heu; docs/algorithm.md): each cfgs/agent/b2pd_<backbone>.yaml sets it
anchor_std: 0.5           # sigma0 of `rkl`, the std of the Gaussian put on the anchor
anchor_eps: 1e-3          # anchors clipped to +-(1 - anchor_eps) before any inverse tanh (atanh(1 - 1e-3) = 3.8)
target_noise: sda         # sda | gaussian | linear_decay | none (eqs. target_q_loss, noise_schedule)
target_noise_std: 0.2     # SDA's maximum, TD3's noise scale; the fixed std of `gaussian`
target_noise_clip: 0.5    # TD3's noise clip
target_noise_decay_steps: 500000   # `linear_decay`: 0.2 -> 0 over this many agent steps
prior_state_noise: 0.0    # eps_s of the noisy-prior study
prior_action_noise: 0.0   # eps_a of the noisy-prior study
prior_updates_encoder: false
hidden_dim: ${agent.hidden_dim}   # as wide as the backbone's networks (the paper "strictly replicates" SAC's structure); BCQ's VAE uses 750
lr: ${agent.lr}           # the backbone's learning rate
seed: ${seed}
