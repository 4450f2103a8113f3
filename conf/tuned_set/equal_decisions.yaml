# @package _global_
# Selects conf/tuned/equal_decisions/<action>.yaml (set by experiment=equal_decisions).
