# @package _global_
# No per-method learner values beyond conf/action/*.yaml (the default). See conf/config.yaml.
