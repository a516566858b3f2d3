# Residual PPO on the truck tasks: u = clip(u_smc_qft + scale * a, -1, 1), a in [-1, 1].
# Same PPO hyperparameters as ppo_truckseat.yaml (RL Baselines3 Zoo "Pendulum-v1" base, see there),
# with a small initial policy noise so the agent starts near the smc_qft controller.
algo: ppo
total_timesteps: 200000
num_envs: 16
env_kwargs: {}
decimation: 1
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual:
  enabled: true
  baseline: smc_qft
  scale: 0.2                 # at most 20 % of the valve command range on top of smc_qft
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  log_std_init: -2.0         # Zoo HalfCheetahBulletEnv-v0 value: start close to the baseline
algo_kwargs:
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 4
eval: {freq: 40000, episodes: 4, seed: 5000, baseline_reference: smc_qft}
checkpoint: {freq: 40000}
