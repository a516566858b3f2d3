# The standard sweep of protocol 2 (docs/protocol.md): every learning method with its configuration
# tuned on validation (train/configs/tuned_learners.json: its defaults plus 24 TPE trials per task,
# train/tuning.py), on every official task, 10 training seeds (the protocol's minimum for a
# published comparison), the standard tier: 900 s of simulated experience summed over the training
# envs for every method, sized from tuned PPO's validation curves (docs/results.md, "Sizing the
# standard tier"), evaluated once on the test split. Every learned trial also scores about 4 of
# its checkpoints on validation (the learning curves).
#
# A method joins this file when its tuning is shipped, and its part runs from a clean checkout of
# that commit into a folder of its own (two parts can run at once, one per core):
#   seat-env sweep train/sweeps/standard.yaml --algorithms ppo --out runs/standard_v2/ppo --num-cpus 1
# The reference policies are not listed: their test runs are docs/results/references (evaluated
# once), pooled with the parts into one report:
#   seat-env report runs/standard_v2/ppo ... docs/results/references --allow-mixed
name: standard
tier: standard
split: test
validation_curve: 4
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
algorithms:
  - {name: ppo, tuned: train/configs/tuned_learners.json}
  - {name: sbx_sac, tuned: train/configs/tuned_learners.json}
