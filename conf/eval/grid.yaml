# Fixed-grid evaluation (paper): hole offsets x, y in grid_mm, trials per position, deterministic
# policy, estimation error and noise resampled per episode from fixed seeds shared by all methods.
grid_mm: [-50.0, 0.0, 50.0]   # hole offsets per axis, mm (3x3 grid)
trials: 3                     # episodes per grid position (27 in all)
every: 250000                 # evaluate (and checkpoint) every this many training steps, counted in budget.unit
at_start: false               # also evaluate the untrained policy at step 0
seed: 12345                   # base seed of evaluation episodes (episode k uses seed + k)
save_trajectory_hz: 100       # rate the saved evaluation trajectories are decimated to (metrics use 1 kHz)
