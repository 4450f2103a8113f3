# Fixed-grid evaluation (paper): hole offsets x, y on a grid, trials per position, the
# deterministic policy, estimation error and noise resampled per episode from fixed seeds shared
# by every method. Its fields and defaults (the 3x3 grid of -50, 0, 50 mm, 3 trials, every 250,000
# steps of budget.unit): parl.evaluation.config.EvalConfig.
{}
