# The standard sweep of the protocol (docs/protocol.md): every learning method from scratch on
# every official task, 10 training seeds (the protocol's minimum for a published comparison), the
# standard budget, plus the reference policies. The residual learners join once they are tuned on
# validation (train/tuning.py; protocol 1 chose their recipes on test). The standard tier is 900 s of
# simulated experience summed over the training envs for every method (900 000 decisions at 1 kHz,
# 180 000 at 200 Hz), sized from tuned PPO's validation curves (docs/results.md, "Sizing the
# standard tier").
# SAC and TD3 run their configs' replay ratio (a gradient step per 4 decisions); on the 2-core VM
# it runs in parts across days (resumable), on a Ray cluster with --address.
name: standard
tier: standard
split: test
validation_curve: 4          # about 4 checkpoints of every learned trial scored on validation (learning curves)
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
algorithms:
  - ppo
  - sac
  - td3
  - smc_qft
  - smc_qft_tuned            # the tuned references (baselines/data/tuned.json, chosen on validation)
  - smc_sat
  - smc_sat_tuned
  - smc
  - skyhook
  - skyhook_tuned
  - passive
  - locked
