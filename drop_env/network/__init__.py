"""Networks: connectivity rules and the Network itself (its static equilibrium, which needs
the force law, is :func:`drop_env.relax`)."""
from .network import Network
from .rules import RULES
from .spec import NetworkSpec

__all__ = ["Network", "NetworkSpec", "RULES"]
