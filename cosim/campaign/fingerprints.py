"""What a campaign point's result depends on besides its values: the files it reads, the code, the packages.

A point's id hashes these too, so that a new FMU, a change of a slave's (or the master's) source, another
model file a slave loads or another version of a numerical package re-runs the points it may change, and a
change elsewhere (a study, the CLI, the docs) reuses them. The code is the source of the modules that the
scenario's Python slaves and the co-simulation core import, found by reading their `import cosim...`
statements (the slave registry imports every slave at run time; only the ones the scenario uses count).
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

import cosim
from cosim.observers import package_versions
from cosim.scenario import Scenario
from cosim.slaves.python_slave import PythonSlave, registered_types, slave_class

#: the modules every co-simulation runs through, whatever its slaves
CORE = ("cosim.campaign.worker",)
PACKAGE = Path(cosim.__file__).parent


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _source(module: str) -> Path | None:
    """The source file of a cosim module, None for a name that is no module (an attribute of one)."""
    base = PACKAGE.joinpath(*module.split(".")[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imported(module: str, path: Path) -> set[str]:
    """The cosim modules a source file imports (`from cosim import x` may name a module or an attribute)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names |= {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
    return {name for name in names if name.split(".")[0] == "cosim" and name != module}


def code_closure(modules: list[str], skipped: frozenset[str] = frozenset()) -> dict[str, Path]:
    """The source file of every cosim module that `modules` import, directly or not, themselves included,
    not following into the `skipped` ones."""
    found: dict[str, Path] = {}
    pending = list(modules)
    while pending:
        module = pending.pop()
        if module in found or module in skipped or (path := _source(module)) is None:
            continue
        found[module] = path
        parent = module.rpartition(".")[0]
        pending += sorted(_imported(module, path)) + ([parent] if parent else [])  # a package's __init__ runs
    return found


def _parameter_files(slave: PythonSlave) -> dict[str, str]:
    files = {}
    for parameter in slave.PARAMETERS:
        value = getattr(slave.parameters, parameter.name, None)
        if parameter.kind == "path" and value:
            files[parameter.name] = _file_sha256(Path(value)) if Path(value).is_file() else "missing"
    return files


def fingerprints(scenario: Scenario) -> dict:
    """The SHA-256 of each FMU and of each file a Python slave's path parameter names, one of the code the
    run imports, and the installed versions of the packages (cosim's own is the code's fingerprint)."""
    python_slaves = {name: s for name, s in scenario.slaves.items() if isinstance(s, PythonSlave)}
    fmus = {name: _file_sha256(Path(s.path)) for name, s in scenario.slaves.items() if hasattr(s, "path")}
    files = {name: f for name, s in python_slaves.items() if (f := _parameter_files(s))}
    modules = {type(s).__module__ for s in python_slaves.values()} | set(CORE)
    unused = frozenset(slave_class(t).__module__ for t in registered_types()) - modules
    code = hashlib.sha256()
    for module, path in sorted(code_closure(sorted(modules), unused).items()):
        code.update(module.encode() + b"\0" + path.read_bytes() + b"\0")
    versions = {name: v for name, v in package_versions().items() if name != "cosim"}
    return {"fmus": fmus, "files": files, "code": code.hexdigest(), "packages": versions}
