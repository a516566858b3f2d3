# Residual SAC with an observation history: the next thing a researcher tries after the
# residual variants (docs/results.md, "What moved the IQM"). Written down before it ran.
# * sac_residual[history4]: sac_residual exactly as in residual_variants.yaml (a 5 % correction,
#   zero-initialised, smc_qft's action in the observation, a gradient round per 16 decisions,
#   decimation 5), and the agent sees its last 4 observations (frame_stack: 4; 20 ms at the
#   agent's 200 Hz, oldest first, zero-padded at an episode's start). The only change: what
#   the agent sees. Sensor noise and the actuator delay of TruckSeatRandom, and the road's
#   broadband input, are what a single observation cannot filter or predict.
# The short tier (250 s of simulated experience: 50 000 decisions at 200 Hz, as protocol 1's short
# tier gave SAC), every official task, training seeds 0-4, test seeds, so that its results line
# up with sac_residual's in docs/results/residual_variants.
name: residual_history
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
  - name: sac_residual
    set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4, zero_init: true,
          residual.scale: 0.05, residual.obs_baseline_action: true}
    variants:
      history4: {frame_stack: 4}
  - smc_qft
