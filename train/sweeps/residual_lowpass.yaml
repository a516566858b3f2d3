# Residual SAC with its correction smoothed inside the policy: the next thing a researcher tries
# after the residual variants (docs/results.md, "What moved the IQM"), where residual SAC
# chattered twice as much as smc_qft on TruckSeat. Written down before it ran.
# * sac_residual[lowpass20]: sac_residual exactly as in residual_variants.yaml (a 5 % correction,
#   zero-initialised, smc_qft's action in the observation, a gradient round per 16 decisions,
#   decimation 5), and the correction passes a first-order low-pass at 20 Hz inside the policy
#   (residual.lowpass_hz: 20; its state is appended to the agent's observation; docs/training.md).
#   20 Hz is the edge of the chattering metric's band (its high-pass, and hp_cutoff_hz's
#   default): the agent's 200 Hz held steps reach the valve smoothed, while the Wk comfort band
#   (weighted most at 4-12.5 Hz) stays within the filter's pass band.
# The short tier (250 s of simulated experience: 50 000 decisions at 200 Hz, as protocol 1's short
# tier gave SAC), every official task, training seeds 0-4, test seeds, so that its results line
# up with sac_residual's in docs/results/residual_variants.
name: residual_lowpass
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
      lowpass20: {residual.lowpass_hz: 20.0}
  - smc_qft
