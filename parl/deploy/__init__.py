"""Deployment: an exported policy (parl.export) on a robot.

``robot``      the robot contract (`RobotInterface`, `RobotState`, frames, units, rates, bounds).
``runtime``    `PolicyRuntime`: the 100 Hz control-side loop (numpy + a torch.export program; no TorchRL/Hydra).
``sim_robot``  `SimRobot`: the contract implemented over the MuJoCo simulation (imports MuJoCo).

Submodules are imported explicitly (``from parl.deploy.runtime import PolicyRuntime``) so the
robot side never loads the simulator.
"""
