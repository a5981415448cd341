"""Environments for learning agents: the dm_env and Gymnasium interfaces to any scenario."""
