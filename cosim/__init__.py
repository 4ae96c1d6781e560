"""cosim: an FMI co-simulation master with Python slaves, built for the anode-regulator lifetime study."""

__version__ = "0.1.0"
