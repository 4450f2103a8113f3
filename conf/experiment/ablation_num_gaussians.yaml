# @package _global_
# Ablation (paper's future work): number N of Gaussian attractors of the APF interface.
#   python -m parl.main -m experiment=ablation_num_gaussians        (4 runs: N = 0, 1, 2, 4)
# The per-Gaussian range lists must have N entries, so they are null here and the interface
# takes parl.control.apf.default_gaussian_ranges(N) (N = 2: the paper's values). Add seed=0,1,2
# on the command line for more seeds.
defaults:
  - override /action: apf
action:
  gaussian_weight_ranges: null
  gaussian_sigma_ranges_mm: null
hydra:
  sweeper:
    params:
      action.num_gaussians: 0,1,2,4
