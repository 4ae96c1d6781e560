"""Co-simulation slaves: the protocol, FMU adapters and Python slaves."""

from cosim.slaves.base import Causality, Slave, VariableInfo, VariableType
from cosim.slaves.python_slave import PythonSlave, create_python_slave, register, registered_types

__all__ = ["Causality", "PythonSlave", "Slave", "VariableInfo", "VariableType", "create_python_slave",
           "register", "registered_types"]
