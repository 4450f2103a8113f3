"""Action interfaces: each maps the policy's normalized action to physical parameters (a TorchRL
Transform) and owns the numpy reference law that turns those parameters into a bounded
impedance equilibrium. A module here registers its interface on import (`@register`), and every
module of this package is imported below, so adding one is adding its file (docs/adding_an_interface.md);
an interface outside parl is named by `action.cls` instead (base.interface_class)."""
import importlib
import pkgutil

from parl.interfaces.base import ActionInterface, register, get_interface, interface_class, INTERFACES, REFERENCE_BOUNDS
from parl.interfaces.context import LawContext

# Not interfaces: the contract, the law's context, and the TorchRL half (loaded on first use).
_SUPPORT = {"base", "context", "transform"}
for _m in pkgutil.iter_modules(__path__):
    if _m.name not in _SUPPORT:
        importlib.import_module(f"{__name__}.{_m.name}")   # registration

__all__ = ["ActionInterface", "InterfaceTransform", "LawContext", "register", "get_interface", "interface_class",
           "INTERFACES", "REFERENCE_BOUNDS"]


def __getattr__(name: str):
    # InterfaceTransform (TorchRL) on first use: the numpy reference laws import without TorchRL.
    if name == "InterfaceTransform":
        from parl.interfaces.transform import InterfaceTransform
        return InterfaceTransform
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
