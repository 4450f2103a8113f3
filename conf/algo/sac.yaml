# Soft Actor-Critic with parl's FastSACLoss (a TorchRL SACLoss subclass with a plain-tensor forward:
# same parameters, state_dict, SoftUpdate, losses and gradients; ~1.5x the stock loss's updates/s
# on CPU; docs/performance.md). Its fields, their defaults (the paper's 2x256 ReLU networks, batch
# 256, tau 0.005, one gradient step per decision) and docs: parl.agents.sac_config.SACConfig. lr,
# gamma, buffer and warm-up are per method (conf/tuned/<action>/base.yaml). algo=sac_torchrl: the
# stock SACLoss.
{}
