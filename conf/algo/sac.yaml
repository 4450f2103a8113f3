# Soft Actor-Critic (TorchRL SACLoss). Paper: 2x256 ReLU actor and twin critics, batch 256,
# tau 0.005, one gradient step per decision. lr, gamma, buffer and warm-up are per method
# (set in action/*.yaml).
name: sac
hidden_sizes: [256, 256]   # actor and each critic
activation: relu
batch_size: 256
tau: 0.005                 # target smoothing coefficient
lr: 3.0e-4                 # Adam learning rate for actor, critics and temperature
gamma: 0.995               # discount per decision
buffer_size: 200000        # replay capacity in decisions
warmup_decisions: 30000    # random-action decisions before learning starts
utd_ratio: 1.0             # gradient steps per collected decision
frames_per_batch: 16       # decisions collected between update rounds
alpha_init: 1.0            # initial entropy temperature (auto-tuned towards -dim(A))
