# @package _global_
# Tiny, verbose, no logger: for stepping through the pipeline.
defaults:
  - override /experiment: smoke
progress: true
