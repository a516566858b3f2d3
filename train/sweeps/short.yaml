# The published sweep (docs/results.md): the protocol's short tier (50 000 decisions) on every
# official task, training seeds 0-4, scored on the test seeds, plus the six reference policies.
# Its trials recorded 4.6 h of one worker on the 2-core VM (docs/results.md, "Cost"): the off-policy learners (SAC, TD3) take one
# gradient step per 16 decisions here (their configs' 1 per 4 would triple the sweep's cost);
# PPO and residual PPO run their configs as shipped. The protocol's standard tier is
# train/sweeps/standard.yaml.
name: short
tier: short
split: test
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4]
algorithms:
  - ppo
  - ppo_residual
  - {name: sac, set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4}}
  - {name: td3, set: {algo_kwargs.train_freq: 16, algo_kwargs.gradient_steps: 4}}
  - smc_qft
  - smc_sat
  - smc
  - skyhook
  - passive
  - locked
