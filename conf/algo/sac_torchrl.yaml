# SAC with TorchRL's stock SACLoss (the reference implementation parl's default algo=sac
# reproduces). Everything else as algo=sac (conf/algo/sac.yaml); same checkpoints.
defaults:
  - sac
  - _self_

loss: torchrl              # torchrl.objectives.SACLoss (fp32 only: matmul_precision must stay fp32)
