"""Gymnasium environments. Importing this package registers the terrainrun ids."""
from terrainrun.envs.registration import ENV_IDS, register_envs

register_envs()

__all__ = ["ENV_IDS", "register_envs"]
