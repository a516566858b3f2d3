# The reference controllers on protocol 2's test split, each evaluated once: the chapter's
# (at their printed values, a priori) and the tuned ones (baselines/data/tuned.json: each task's
# best of 24 trials of a seeded TPE search on the validation split, python -m train.tuning). No training:
# the question it answers is what a retuned classical controller gains over the chapter's on
# each metric, the bar a learned method has to clear (docs/results.md).
name: references
split: test
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0]
algorithms:
  - smc_qft
  - smc_qft_tuned
  - smc_sat
  - smc_sat_tuned
  - skyhook
  - skyhook_tuned
  - smc
  - passive
  - locked
