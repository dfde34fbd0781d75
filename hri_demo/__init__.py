"""hri_demo: a PyBullet benchmark and demo for proactive human-robot collaboration."""

from gymnasium.envs.registration import register, registry

ENV_ID = "hri_demo/Collab-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="hri_demo.envs.collab:CollabEnv")
