"""drop_env: the spring-mass network of a vibrated liquid drop, as a validated simulator,
its analyses, Gymnasium environments and PPO baselines."""
from .network import Network, NetworkSpec
from .physics import Rollout, Stability, State
from .scene import Scene
from .kernel import build_kernel, relax
from . import envs  # registers the ids

__version__ = "0.1.0"
__all__ = ["Scene", "NetworkSpec", "Network", "relax", "Stability", "State", "Rollout", "build_kernel"]
