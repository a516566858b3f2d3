# The protocol's short tier (250 s of simulated experience summed over the training envs, the same
# for every method: 250 000 decisions of PPO at 1 kHz, 50 000 of SAC and TD3 at 200 Hz) on every
# official task, training seeds 0-4, scored on the test seeds, plus the six reference policies.
# Under protocol 1 (short tier: 50 000 decisions, so PPO saw 50 s) it was the published sweep of
# docs/results.md (docs/results/short, 4.6 h of one worker on the 2-core VM); at protocol 2's
# short tier PPO's trials take about 5x as long. The off-policy learners (SAC, TD3) take one
# gradient step per 16 decisions here (their configs' 1 per 4 would triple their cost);
# PPO runs its config as shipped. The protocol's standard tier is train/sweeps/standard.yaml.
# The residual learners' recipes were chosen on protocol 1's test split: protocol 2 tunes its residual
# learners on validation (train/tuning.py) and evaluates the chosen configuration on test once.
name: short
tier: short
split: test
validation_curve: 4          # about 4 checkpoints of every learned trial scored on validation (learning curves)
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4]
algorithms:
  - ppo
  - {name: sac, set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4}}
  - {name: td3, set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4}}
  - smc_qft
  - smc_sat
  - smc
  - skyhook
  - passive
  - locked
