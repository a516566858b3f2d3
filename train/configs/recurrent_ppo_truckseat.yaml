# RecurrentPPO (sb3-contrib, LSTM policy) on the truck tasks: ppo_truckseat.yaml's settings with SB3-contrib's
# MlpLstmPolicy (sb3-contrib defaults: a 256-unit LSTM each for actor and critic, then the MLP heads as in PPO).
algo: recurrent_ppo
total_timesteps: 1000000
num_envs: 16                 # seat: the batched env is cheap per env; 16 x 256 = 4096 samples per update
env_kwargs: {}               # e.g. {episode_duration: 2.0} for shorter training episodes
decimation: 1                # agent acts at 1 kHz (the servo valve needs fast commands)
normalize:
  obs: true                  # seat: observations mix m, m/s, Pa scales (Zoo normalises HalfCheetah/Bullet too)
  reward: false              # rewards are already in (0, 1]
  clip_obs: 10.0
residual:
  enabled: false             # see ppo_residual_truckseat.yaml
  baseline: smc_qft
  scale: 0.2
policy: MlpLstmPolicy
policy_kwargs:
  net_arch: [64, 64]         # SB3 default for PPO MlpPolicy
  log_std_init: -1.0         # seat: start with moderate exploration (Zoo HalfCheetahBullet uses -2)
algo_kwargs:
  n_steps: 256               # seat: per env (Zoo Pendulum: 1024 with 4 envs); 16 x 256 = 4096 per update
  batch_size: 256            # seat: larger minibatch for 4096 samples (SB3 default 64)
  n_epochs: 10               # Zoo Pendulum-v1
  gamma: 0.98                # seat: 0.98 at 1 kHz = ~50 ms horizon (Zoo Pendulum: 0.9 at 20 Hz)
  gae_lambda: 0.95           # Zoo Pendulum-v1
  learning_rate: 3.0e-4      # seat: SB3 default (Zoo Pendulum's 1e-3 was unstable with 1 kHz noise)
  clip_range: 0.2            # Zoo Pendulum-v1
  ent_coef: 0.0              # Zoo Pendulum-v1
  use_sde: true              # Zoo Pendulum-v1 (gSDE: smooth exploration, less chattering)
  sde_sample_freq: 4         # Zoo Pendulum-v1
eval:
  freq: 50000                # timesteps (summed over envs) between evaluations
  episodes: 4                # held-out seeds 5000..5003
  seed: 5000
  baseline_reference: smc_qft
checkpoint:
  freq: 50000
