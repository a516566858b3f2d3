# Smoke sweep (the default test suite runs it, with a resume): 2 algorithms x 1 task x 2 seeds x
# 2 s of simulated experience (the smoke tier: 2000 decisions at 1 kHz over the 4 envs), 0.5 s episodes. Its scores are NOT the protocol's (short episodes, tiny budget).
# The task is PaperSeat: on a cold numba cache (as in CI) the seat-only kernels compile faster than the
# truck's (seat_env/_jit.py: 9.0-9.4 s against 11.5 s for a first TruckSeat env); every env of this file
# has fewer than 8 envs, so none compiles the vectorised truck kernel (~90 s cold).
name: smoke
tier: smoke
split: test
tasks: [PaperSeat]
seeds: [0, 1]
eval_env_kwargs: {episode_duration: 0.5, t_reach: 0.25}
validation_curve: 2          # 2 of the 10 checkpoints of every trial (train.protocol.run_schedule) scored on validation
algorithms:
  - name: ppo
    set: {num_envs: 4, env_kwargs.episode_duration: 0.5, algo_kwargs.n_steps: 250, algo_kwargs.batch_size: 250,
          algo_kwargs.n_epochs: 2, eval.episodes: 1, eval.env_kwargs.episode_duration: 0.5, log_formats: [csv]}
  - name: ppo_residual
    set: {num_envs: 4, env_kwargs.episode_duration: 0.5, algo_kwargs.n_steps: 250, algo_kwargs.batch_size: 250,
          algo_kwargs.n_epochs: 2, eval.episodes: 1, eval.env_kwargs.episode_duration: 0.5, log_formats: [csv]}
