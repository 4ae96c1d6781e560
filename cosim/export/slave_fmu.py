"""A registered Python slave exported as a Co-Simulation FMU: FMI 3.0 with pythonfmu3, FMI 2.0 with pythonfmu.

The FMU holds a five-line script whose class mixes cosim.export.slave_facade.SlaveFacade into the library's
slave class, and resources/slave.json with the slave type and the parameter values given (checked here, as a
scenario's are); everything else, the variables included, comes from the slave's declarations when the FMU is
loaded. Running it needs a Python with this cosim installed (the FMU embeds no interpreter). The builders'
model description is checked with fmpy.validation before the FMU is moved to its place.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from cosim import __version__
from cosim.errors import CosimError, ExportError, shown_path
from cosim.export.slave_facade import CONFIGURATION
from cosim.slaves.python_slave import slave_class

FMI_VERSIONS = (3, 2)
_LIBRARY = {3: ("pythonfmu3", "Fmi3Slave"), 2: ("pythonfmu", "Fmi2Slave")}
_SCRIPT = '''"""The FMU's slave: cosim's {type_name} behind pythonfmu (see cosim.export.slave_facade)."""

from {library} import {base}

from cosim.export.slave_facade import SlaveFacade


class CosimSlave(SlaveFacade, {base}):
    fmi_version = {version}
{keep_alive}'''
#: pythonfmu 0.7.0's loader (FMI 2.0) releases one reference to this module's globals that it does not own at
#: every instantiation (findClass: Py_DECREF of PyModule_GetDict's borrowed dict), which frees them after the
#: first: a second instance in the process fails ("module has no attribute 'CosimSlave'", PythonFMU issue #228)
#: and the process may crash at exit. The script holds enough references for as many instances per process.
_FMI2_KEEP_ALIVE = """
_INSTANCES_PER_PROCESS = [globals()] * 100_000  # see cosim.export.slave_fmu._FMI2_KEEP_ALIVE
"""


def export_slave(type_name: str, parameters: dict, output: str | Path, fmi_version: int = 3) -> Path:
    """Write the Python slave `type_name` with these parameter values (the rest at their defaults) as an FMU
    at `output`; a wrong type or value is a CosimError (a ParameterError names the parameter)."""
    if fmi_version not in FMI_VERSIONS:
        raise CosimError(f"FMI version {fmi_version} is not one of {', '.join(map(str, FMI_VERSIONS))}")
    cls = slave_class(type_name)
    parameters = cls.paths_resolved(parameters, Path.cwd())  # the FMU runs elsewhere
    cls(type_name.replace("-", "_"), **parameters)  # checks every value before building
    library, base = _LIBRARY[fmi_version]
    output = Path(output)
    with tempfile.TemporaryDirectory(prefix="cosim-export-") as folder:
        folder = Path(folder)
        script = folder / f"cosim_slave_fmi{fmi_version}.py"  # one module name per FMI version (the facade's docstring)
        script.write_text(_SCRIPT.format(type_name=type_name, library=library, base=base, version=fmi_version,
                                         keep_alive=_FMI2_KEEP_ALIVE if fmi_version == 2 else ""),
                          encoding="utf-8")
        configuration = folder / CONFIGURATION
        configuration.write_text(json.dumps({"cosim": __version__, "type": type_name,
                                             "parameters": parameters}, indent=1),
                                 encoding="utf-8")
        built = _build(library, script, configuration, folder / "built")
        _validate(built)
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(built, output)
        except OSError as error:
            raise CosimError(f"-o {shown_path(output)}: cannot write it ({error.strerror or error})") from None
    return output


def _build(library: str, script: Path, configuration: Path, dest: Path) -> Path:
    """The library's builder in a fresh interpreter that imports this cosim: a pythonfmu FMU loaded in this
    process puts the copy of the library it carries (resources/pythonfmu, without the binaries, deleted with
    the FMU) first on sys.path, and a builder imported from there writes an FMU without binaries."""
    package_root = str(Path(__file__).resolve().parents[2])
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [package_root,
                                                                             os.environ.get("PYTHONPATH")]))}
    done = subprocess.run([sys.executable, "-m", library, "build", "-f", str(script), "-d", str(dest),
                           str(configuration)], capture_output=True, text=True, env=environment)
    built = sorted(dest.glob("*.fmu"))
    if done.returncode or not built:
        lines = (done.stderr or done.stdout).strip().splitlines() or ["no output"]
        raise ExportError(f"{library} could not build the FMU: {lines[-1][:200]}")
    return built[0]


def _validate(fmu: Path) -> None:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(fmu))
    if problems:
        raise ExportError(f"the exported FMU is not valid: {'; '.join(problems)}")
