# Two parallel local jobs with joblib (one per core): python -m parl.main -m hydra/launcher=local2 ...
defaults:
  - joblib
n_jobs: 2        # parallel jobs
backend: loky    # separate processes
