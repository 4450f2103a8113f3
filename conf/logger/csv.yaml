# TorchRL CSVLogger scalars under <run>/logs (train.csv/eval.csv are written regardless).
backend: csv
