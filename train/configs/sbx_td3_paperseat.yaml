# SBX TD3 (JAX) on PaperSeat (seat-only model): td3_paperseat.yaml's settings unchanged, so the two compare one to one.
algo: sbx_td3
total_timesteps: 200000
num_envs: 4                  # seat: a few envs
env_kwargs: {}
decimation: 5                # seat: agent at 200 Hz
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual: {enabled: false, baseline: smc_qft, scale: 0.2}
policy: MlpPolicy
policy_kwargs: {net_arch: [400, 300]}   # Zoo Pendulum-v1
action_noise: {type: normal, std: 0.1}  # Zoo Pendulum-v1
algo_kwargs:
  learning_rate: 1.0e-3      # Zoo Pendulum-v1
  buffer_size: 200000        # Zoo Pendulum-v1
  gamma: 0.98                # Zoo Pendulum-v1
  learning_starts: 10000     # Zoo Pendulum-v1
  batch_size: 256            # SB3 default
  train_freq: 4              # seat: per-episode updates are too coarse for 2000-decision episodes
  gradient_steps: 4          # seat
eval: {freq: 20000, episodes: 4, seed: 5000, baseline_reference: smc_qft}
checkpoint: {freq: 20000, save_replay_buffer: true}
