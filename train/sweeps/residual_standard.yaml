# The protocol's standard tier (1 500 s of simulated experience: 1 500 000 decisions at 1 kHz;
# protocol 1's was 300 000 decisions, docs/results/residual_standard) for residual PPO with the conservative recipe of
# train/sweeps/residual_variants.yaml (docs/results.md, "Residual variants"): does a longer budget
# move it past smc_qft? Every official task, training seeds 0-4, test seeds.
name: residual_standard
tier: standard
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
  - smc_qft
