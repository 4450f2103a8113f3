"""Action interfaces: each maps the policy's normalized action to physical parameters (a TorchRL
Transform) and owns the numpy reference law that turns those parameters into a bounded
impedance equilibrium. Add one by writing a file here and registering it (see docs)."""
from parl.interfaces.base import ActionInterface, register, get_interface, INTERFACES, REFERENCE_BOUNDS
from parl.interfaces import apf, tcp_vel, tcp_pose, vices  # noqa: F401  (registration)

__all__ = ["ActionInterface", "InterfaceTransform", "register", "get_interface", "INTERFACES", "REFERENCE_BOUNDS"]


def __getattr__(name: str):
    # InterfaceTransform (TorchRL) on first use: the numpy reference laws import without TorchRL.
    if name == "InterfaceTransform":
        from parl.interfaces.transform import InterfaceTransform
        return InterfaceTransform
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
