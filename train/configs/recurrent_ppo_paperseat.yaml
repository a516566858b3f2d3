# RecurrentPPO (sb3-contrib, LSTM policy) on PaperSeat (seat-only model): ppo_paperseat.yaml's settings with SB3-contrib's
# MlpLstmPolicy (sb3-contrib defaults: a 256-unit LSTM each for actor and critic, then the MLP heads as in PPO).
algo: recurrent_ppo
total_timesteps: 500000
num_envs: 16                 # seat: batched env
env_kwargs: {}
decimation: 1
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual: {enabled: false, baseline: smc_qft, scale: 0.2}
policy: MlpLstmPolicy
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
