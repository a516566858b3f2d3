# SBX SAC's third-round space: the declared one (train/tuning.py) with the ends its search chose
# widened, per docs/protocol.md's range rule: the discount (0.9995 on PaperSeat and TruckSeat, a
# 10 s horizon at 200 Hz) up to 0.9998, as PPO's fourth round widens it, and the learning rate
# (1.14e-4 on TruckSeat, of 1e-4) down to PPO's 1e-5. It replaces the declared space of SAC and
# TD3 only where its search scores at least as well on validation across the tasks both finished.
algo_kwargs.learning_rate: {low: 1.0e-5, high: 3.0e-3}
algo_kwargs.gamma: [0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9998]
decimation: [1, 2, 5, 10, 20]
algo_kwargs.tau: {low: 0.001, high: 0.05}
interface.type: [native, force]
