"""TorchRL and gymnasium faces of the peg-in-hole task."""
