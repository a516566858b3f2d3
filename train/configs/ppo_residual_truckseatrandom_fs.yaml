# Residual PPO on smc_qft for SeatEnv/TruckSeatRandom-v0 (shipped as learned:TruckSeatRandom) with a
# frame-stacked observation (last 8) and a training-only penalty on the high-passed applied action.
#   u = clip(u_smc_qft + scale * a, -1, 1), a in [-1, 1]
# The policy's action-mean layer starts at zero (zero_init), so the untrained agent *is* smc_qft;
# the baseline's own action is an extra observation entry (obs_baseline_action).
# PPO base: RL Baselines3 Zoo ppo.yml Pendulum-v1 (n_epochs 10, gae_lambda 0.95, clip 0.2,
# ent_coef 0); seat: values marked below.
algo: ppo
total_timesteps: 250000
num_envs: 16
env_kwargs:
  episode_duration: 5.0        # seat: shorter training episodes (more resets / randomised draws per step)
  # seat: training-only reward shaping: the default chattering weight (0.5) makes the action
  # increments ~1 % of the step cost under sensor noise; 20 makes them comparable to tracking
  # and comfort 0.1 -> 0.5 (ISO 2631 a_wk is the largest part of the cost; weight it more)
  reward_weights: {chattering: 20.0, comfort: 0.5}
decimation: 1                  # seat: act every physics step (decimation holds noisy corrections)
frame_stack: 8                 # seat: the last 8 observations (8 ms of history: lets the agent filter sensor noise)
normalize: {obs: true, reward: false, clip_obs: 10.0}
residual:
  enabled: true
  baseline: smc_qft
  scale: 0.2                 # seat: 20 % of the valve command range on top of smc_qft
  obs_baseline_action: true
  hp_penalty: 100.0            # seat: training-only reward -= w * HP20Hz(applied action)^2 (smc_qft: ~1.3e-3 mean)
  hp_cutoff_hz: 20.0
zero_init: true
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  log_std_init: -2.5           # seat: small exploration around the baseline
algo_kwargs:
  n_steps: 256
  batch_size: 512
  n_epochs: 5                  # seat: 10 -> 5 (2-core CPU budget)
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 1.0e-4        # seat: 3e-4 -> 1e-4, a correction of a working controller
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: false               # seat: plain Gaussian noise (gSDE's scale grows with the features)
# model selection on the shaped training reward, 10 s episodes, seeds 5000-5003
eval: {freq: 50000, episodes: 4, seed: 5000, baseline_reference: smc_qft,
       env_kwargs: {episode_duration: 10.0}}
checkpoint: {freq: 50000}
