"""Training: SAC over the peg-in-hole env with periodic grid evaluation and checkpoints."""
