# Residual PPO's third-round space: the second's (ppo_residual_r2/space.yaml, which the range rule
# kept over the first: a mean validation score of 1.120 against 1.113) widened at the ends its
# choices sat at: the discount down to 0.95 and the initial log-std down to -5 (TruckSeatRandom's
# 0.98 and -4). The other ends stay: the discount at 0.9998, as SAC's does (TruckSeat's choice, at
# its 100 Hz a 50 s horizon: five episodes); the decision interval at 50 control periods
# (PaperSeat's and TruckSeatBump's choice), the longest whose rollout (16 envs x 256 decisions x
# 50 ms = 204.8 s) fits the tuning tier's 250 s: at 100 a trial could not train. Kept only where
# its search scores at least as well on validation across the tasks
# (--against runs/tune_learners/ppo_residual_r2).
algo_kwargs.learning_rate: {low: 1.0e-5, high: 1.0e-2}
algo_kwargs.gamma: [0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9998]
decimation: [1, 2, 5, 10, 20, 50]
policy_kwargs.log_std_init: [-5.0, -4.0, -3.0, -2.0, -1.0, 0.0]
residual.scale: {low: 0.02, high: 0.8}
zero_init: [false, true]
residual.obs_baseline_action: [false, true]
