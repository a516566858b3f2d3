# TQC (sb3-contrib) on the truck tasks: sac_truckseat.yaml's settings (TQC is SAC with truncated quantile
# critics: 2 critics x 25 quantiles, the sb3-contrib defaults) plus the quantiles dropped.
algo: tqc
total_timesteps: 200000
num_envs: 4                  # seat: a few envs (off-policy; one gradient step per env step below)
env_kwargs: {}
decimation: 5                # seat: agent at 200 Hz; 5x fewer gradient steps per simulated second
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual: {enabled: false, baseline: smc_qft, scale: 0.2}
policy: MlpPolicy
policy_kwargs: {net_arch: [256, 256]}   # SB3 SAC default
algo_kwargs:
  learning_rate: 1.0e-3      # Zoo Pendulum-v1
  buffer_size: 200000        # seat: bounded memory (Zoo TD3 Pendulum-v1 uses 200000)
  batch_size: 256            # SB3 default
  gamma: 0.98                # seat: ~250 ms horizon at 200 Hz (Zoo SAC BipedalWalker/HalfCheetahBullet: 0.98)
  tau: 0.005                 # SB3 default
  learning_starts: 5000      # seat: Zoo MuJoCo entries use 10000
  train_freq: 4              # seat: with 4 envs -> 16 transitions per update round
  gradient_steps: 4          # seat: one gradient step per env step on average over envs / 4
  ent_coef: auto             # SB3 default
  top_quantiles_to_drop_per_net: 2   # TQC default (Kuznetsov et al. 2020; Zoo uses 2 too)
eval: {freq: 20000, episodes: 4, seed: 5000, baseline_reference: smc_qft}
checkpoint: {freq: 20000, save_replay_buffer: true}
