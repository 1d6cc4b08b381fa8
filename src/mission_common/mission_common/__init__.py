"""Shared mission domain (pure) and node helpers, below every node package."""
