# PPO's second-round space (train/tuning.py before it was widened, git 2ab31fa^): searched beside the
# declared one so that docs/protocol.md's rule (a widened range is kept only where its search scores at
# least as well on validation across the tasks) can be applied. Not shipped (train.tuning.ship refuses it).
algo_kwargs.learning_rate: {low: 3.0e-5, high: 3.0e-3}
algo_kwargs.gamma: [0.98, 0.99, 0.995, 0.999]
decimation: [1, 2, 5, 10, 20]
policy_kwargs.log_std_init: [-3.0, -2.0, -1.0]
interface.type: [native, force]   # as in the declared space: the comparison differs only in the ranges above
