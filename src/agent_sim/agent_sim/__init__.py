"""Simulated agents: the agent node (motion is in mission_common.motion)."""
