# No scalar logger; train.csv/eval.csv are still written.
backend: none
