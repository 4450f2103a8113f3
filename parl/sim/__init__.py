"""Simulation core: MuJoCo scene, Cartesian impedance controller, F/T sensor and the task."""
