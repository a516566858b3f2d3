# What a researcher tries next when residual PPO does not beat smc_qft (docs/results.md,
# "Residual variants"): the short tier (250 s of simulated experience for each learner: 250 000
# decisions of PPO at 1 kHz, 50 000 of SAC at 200 Hz; protocol 1's short tier was 50 000 decisions
# for both), every official task, training seeds 0-4, test seeds.
# * ppo_residual[conservative]: the recipe of ppo_residual_paperseat.yaml on every task: a
#   smaller correction (5 % of the valve range instead of 20 %), the actor's mean layer zeroed
#   (the agent starts exactly at smc_qft), smc_qft's action in the observation, plain Gaussian
#   noise at log-std -2.5 instead of gSDE at -2, learning rate 1e-4 instead of 3e-4, 5 epochs of
#   512-sample minibatches. On PaperSeat these are its shipped settings already (its trials
#   rerun the short sweep's: a reproducibility check).
# * sac_residual: SAC as the residual learner with the same small zero-initialised correction
#   and the short sweep's SAC cadence (a gradient round per 16 decisions).
name: residual_variants
tier: short
split: test
# Protocol 1's research rounds: these configurations were designed after test results had been
# seen (docs/results.md), so they were chosen on test; protocol 2 refuses them on its test split
# (train.choices). They are read under protocol 1 (load_sweep(version=1)), which made them;
# protocol 2 tunes its residual learners on validation instead (train/tuning.py LEARNER_SPACES).
chosen_on: test
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4]
algorithms:
  - name: ppo_residual
    variants:
      conservative: {residual.scale: 0.05, residual.obs_baseline_action: true, zero_init: true,
                     policy_kwargs.log_std_init: -2.5, algo_kwargs.use_sde: false,
                     algo_kwargs.learning_rate: 1.0e-4, algo_kwargs.n_epochs: 5, algo_kwargs.batch_size: 512}
  - name: sac_residual
    set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4, zero_init: true,
          residual.scale: 0.05, residual.obs_baseline_action: true}
  - smc_qft
