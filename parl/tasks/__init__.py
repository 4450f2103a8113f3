"""Task definitions: what counts as success, the reward and the robot-state observation, each
defined once and shared by the simulator, the training env, the export and the robot runtime.
Numpy, plus numba where installed (parl.control.jit; no torch, TorchRL or MuJoCo), so the
deployment runtime imports them."""
