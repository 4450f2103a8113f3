# Weights & Biases in offline mode: no account, no network; sync later with `wandb sync`.
backend: wandb
project: parl
mode: offline
