# Weights & Biases in offline mode (the defaults of parl.training.loggers.LoggerConfig): no account,
# no network; sync later with `wandb sync`. logger.mode=online logs live.
{}
