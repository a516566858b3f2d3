# PPO's sizing sweep (docs/protocol.md, "Sizing the standard tier"): its tuned configuration
# (train/configs/tuned_learners.json, chosen on validation) trained for twice the provisional
# standard tier, 3 000 s of simulated experience, on every official task, training seeds 0-4,
# about 10 checkpoints of every run scored on the VALIDATION cells. `seat-env size` reads the
# curves (with the other from-scratch learners' sizing sweeps, one file each: a sweep file loads
# only once its tuned entries are shipped, and resumes only from itself).
name: sizing_ppo
budget: 3000
split: validation
validation_curve: 10
tasks: [PaperSeat, TruckSeat, TruckSeatRandom, TruckSeatRoad, TruckSeatBump]
seeds: [0, 1, 2, 3, 4]
algorithms:
  - {name: ppo, tuned: train/configs/tuned_learners.json}
