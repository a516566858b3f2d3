# PPO's fourth-round space: the declared one (train/tuning.py) with the ends its search chose widened,
# per docs/protocol.md's range rule: the initial log-std (-4 on TruckSeat, TruckSeatRandom and
# TruckSeatRoad) down to -5 and the discount (0.9995 on PaperSeat, a 10 s horizon at 200 Hz) up to
# 0.9998. It replaces the declared space only where its search scores at least as well on validation
# across the tasks.
algo_kwargs.learning_rate: {low: 1.0e-5, high: 3.0e-3}
algo_kwargs.gamma: [0.98, 0.99, 0.995, 0.999, 0.9995, 0.9998]
decimation: [1, 2, 5, 10, 20]
policy_kwargs.log_std_init: [-5.0, -4.0, -3.0, -2.0, -1.0]
interface.type: [native, force]
