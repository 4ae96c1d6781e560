"""Failure modes and their severities (the paper's FMEA, Tables 2 and 5): data, no co-simulation."""
