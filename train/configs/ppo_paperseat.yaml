# PPO on PaperSeat (seat-only model, ideal force actuator).
# Base: RL Baselines3 Zoo hyperparams/ppo.yml "Pendulum-v1" (n_steps 1024 x 4 envs, gamma 0.9,
# gae_lambda 0.95, n_epochs 10, lr 1e-3, clip 0.2, use_sde, sde_sample_freq 4); "seat:" = deviation.
algo: ppo
total_timesteps: 500000
num_envs: 16                 # seat: batched env
env_kwargs: {}
decimation: 1
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual: {enabled: false, baseline: smc_qft, scale: 0.2}
policy: MlpPolicy
policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
algo_kwargs:
  n_steps: 256               # seat: 16 x 256 = 4096 per update
  batch_size: 256
  n_epochs: 10               # Zoo Pendulum-v1
  gamma: 0.98                # seat: ~50 ms horizon at 1 kHz
  gae_lambda: 0.95           # Zoo Pendulum-v1
  learning_rate: 3.0e-4      # seat: SB3 default
  clip_range: 0.2            # Zoo Pendulum-v1
  ent_coef: 0.0
  use_sde: true              # Zoo Pendulum-v1
  sde_sample_freq: 4
eval: {freq: 50000, episodes: 4, seed: 5000, baseline_reference: smc_qft}
checkpoint: {freq: 50000}
