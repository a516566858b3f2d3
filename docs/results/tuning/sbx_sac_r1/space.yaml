# SBX SAC's first-round space (train/tuning.py before SAC's and TD3's discount was widened from 0.995
# to 0.9995, where PaperSeat's choice sat at the end of the list): searched beside the declared one so
# that docs/protocol.md's rule (a widened range is kept only where its search scores at least as well
# on validation) can be applied. Not shipped (train.tuning.ship refuses it).
algo_kwargs.learning_rate: {low: 1.0e-4, high: 3.0e-3}
algo_kwargs.gamma: [0.95, 0.98, 0.99, 0.995]
decimation: [1, 2, 5, 10, 20]
algo_kwargs.tau: {low: 0.001, high: 0.05}
interface.type: [native, force]
