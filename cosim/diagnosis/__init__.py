"""Fault diagnosis from identified models: features, the random forest, its file. Numerics only."""
