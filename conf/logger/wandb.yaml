# Weights & Biases in offline mode: no account, no network; sync later with `wandb sync`.
backend: wandb
project: parl               # wandb project name
mode: offline               # offline (no account, no network; `wandb sync` later) | online
