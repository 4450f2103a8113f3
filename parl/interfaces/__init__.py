"""Action interfaces: each maps the policy's normalized action to physical parameters (a TorchRL
Transform) and owns the numpy reference law that turns those parameters into a bounded
impedance equilibrium. Add one by writing a file here and registering it (see docs)."""
from parl.interfaces.base import ActionInterface, InterfaceTransform, register, get_interface, INTERFACES
from parl.interfaces import apf, tcp_vel, tcp_pose, vices  # noqa: F401  (registration)

__all__ = ["ActionInterface", "InterfaceTransform", "register", "get_interface", "INTERFACES"]
