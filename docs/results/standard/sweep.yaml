# The standard sweep of the protocol (docs/protocol.md): every learning method from scratch and as a
# residual on smc_qft, on every official task, 5 training seeds, the standard budget, plus the
# reference policies. SAC and TD3 run their configs' replay ratio (a gradient step per 4 decisions),
# which makes them most of its cost; on the 2-core VM it runs in parts across days (resumable), on a
# Ray cluster with --address (docs/protocol.md, "Why the standard tier stays at 300 000 decisions").
name: standard
tier: standard
split: test
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4]
algorithms:
  - ppo
  - sac
  - td3
  - ppo_residual
  - smc_qft
  - smc_sat
  - smc
  - skyhook
  - passive
  - locked
