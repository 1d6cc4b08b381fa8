"""Learned multi-robot task allocation: encodings, simulator, Q-learning, policies, planner."""
