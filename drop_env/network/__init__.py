"""Networks: connectivity rules, the Network itself, and its static equilibrium."""
from .network import Network
from .relax import Equilibrium, relax
from .rules import RULES
from .spec import NetworkSpec

__all__ = ["Network", "NetworkSpec", "RULES", "relax", "Equilibrium"]
