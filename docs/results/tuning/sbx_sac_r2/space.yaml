# SBX SAC's second-round space (train/tuning.py before SAC's and TD3's discount was widened from
# 0.9995 to 0.9998 and the learning rate from 1e-4 down to 1e-5, where the PaperSeat and TruckSeat
# choices sat at those ends): searched beside the third round, now declared, so that
# docs/protocol.md's range rule could be applied. Not shipped (train.tuning.ship refuses it).
algo_kwargs.learning_rate: {low: 1.0e-4, high: 3.0e-3}
algo_kwargs.gamma: [0.95, 0.98, 0.99, 0.995, 0.999, 0.9995]
decimation: [1, 2, 5, 10, 20]
algo_kwargs.tau: {low: 0.001, high: 0.05}
interface.type: [native, force]
