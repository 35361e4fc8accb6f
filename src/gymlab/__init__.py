"""gymlab: multi-seed REINFORCE and DQN baselines on CartPole-v0 and Acrobot-v1, compiled with JAX.

Importing gymlab registers `gymlab/CartPole-v0`, `gymlab/CartPole-v1` and `gymlab/Acrobot-v1` with
Gymnasium (NumPy classes; neither JAX nor, until you import it, Gymnasium is imported):

    import gymnasium, gymlab
    gymnasium.register_envs(gymlab)          # the Gymnasium 1.x idiom; a no-op beyond the import
    env = gymnasium.make("gymlab/CartPole-v0")
"""

from gymlab.envs.registry import register_on_import as _register_on_import

__version__ = "0.1.0"

_register_on_import()
