"""The RL robot path follower (STAR §5.3): Double DQN on stable-baselines3.

Importing it registers the environment with Gymnasium as ``heatfleet/PathFollow-v0``:
``gym.make("heatfleet/PathFollow-v0", layouts=..., runs=..., pairs=..., cfg=...)`` takes
:class:`heatfleet.rl.env.PathFollowEnv`'s arguments (``heatfleet.rl.agent.replay_env`` builds
them from a pipeline's data folder).
"""

import gymnasium

ENV_ID = "heatfleet/PathFollow-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="heatfleet.rl.env:PathFollowEnv")
