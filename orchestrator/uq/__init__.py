"""Uncertainty quantification: input distributions, sampling designs, variance-based
sensitivity (no physics in this package)."""
