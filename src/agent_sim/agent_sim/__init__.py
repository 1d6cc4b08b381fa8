"""Simulated agents: numpy motion model and the agent node."""
