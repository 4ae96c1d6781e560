"""Modelica source -> explicit ODE in CasADi: pymoca parses and flattens, CasADi solves the algebraic part.

pymoca flattens connect() and flow variables into a DAE  F(der(x), z, x, u, p) = 0  whose unknowns
w = [der(x), z] enter linearly for the models we export. Its Jacobian dF/dw is solved block by block in
block-triangular order (most blocks are the 1x1 aliases connect() creates), which keeps the generated
C code small: der(x) = f(x, u, p) and y = g(x, u, p).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import pymoca.parser
from pymoca import ast as modelica_ast
from pymoca.backends.casadi import generator as pymoca_generator
from pymoca.tree import flatten

from cosim.errors import ExportError

# pymoca 0.12 maps "/" to MX.__div__, which Python 3 CasADi no longer has; use true division.
pymoca_generator.OP_MAP["/"] = "__truediv__"

#: Constructs this exporter cannot translate into a continuous explicit ODE: a pattern and what it is.
UNSUPPORTED = {
    r"\bwhen\b": "when-clause (discrete events)",
    r"\balgorithm\b": "algorithm section",
    r"\binitial\s+equation\b": "initial equation (custom initialisation)",
    r"\btime\b": "the built-in variable time (explicit time dependence)",
    **{rf"\b{name}\s*\(": f"{name}() ({what})" for name, what in (
        ("reinit", "state reinitialisation at an event"), ("pre", "discrete-time variable"),
        ("sample", "clocked event"), ("edge", "discrete-time variable"), ("change", "discrete-time variable"),
        ("delay", "delay differential equation"), ("initial", "initialisation event"))},
}


@dataclass
class Variable:
    """A scalar of the exported model, with the metadata the FMU's modelDescription needs."""

    name: str
    description: str = ""
    unit: str = ""
    start: float | None = None


@dataclass
class ExplicitModel:
    """der(x) = f(x, u, p), y = g(x, u, p), with f and g in one CasADi function (x, u, p) -> (xdot, y)."""

    name: str
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Variable]
    function: ca.Function
    source_files: list[Path] = field(default_factory=list)

    def output_dependencies(self) -> tuple[list[list[int]], list[list[int]]]:
        """Which states (first list) and inputs (second) each output and then each derivative depends on.

        Returned as (outputs, derivatives), each a list of index lists into states + inputs.
        """
        x = ca.SX.sym("x", len(self.states))
        u = ca.SX.sym("u", len(self.inputs))
        p = ca.SX.sym("p", len(self.parameters))
        xdot, y = self.function(x, u, p)
        knowns = ca.vertcat(x, u)
        result = []
        for expr in (y, xdot):
            pattern = ca.jacobian(expr, knowns).sparsity()
            rows: list[list[int]] = [[] for _ in range(expr.numel())]
            for row, col in zip(*pattern.get_triplet()):
                rows[row].append(col)
            result.append([sorted(r) for r in rows])
        return result[0], result[1]


def _strip_comments_and_strings(source: str) -> str:
    """Blank out comments and string literals, keeping line numbers, so keyword scans see only code."""

    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))

    return re.sub(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\])*"', blank, source, flags=re.S)


def check_supported(source: str, path: Path) -> None:
    """Raise ExportError naming the first unsupported construct and its line."""
    code = _strip_comments_and_strings(source)
    for number, line in enumerate(code.splitlines(), start=1):
        for pattern, what in UNSUPPORTED.items():
            if re.search(pattern, line):
                raise ExportError(f"{path}:{number}: unsupported Modelica construct: {what}")


def _number(value: object, what: str) -> float:
    """A numeric value of pymoca's metadata, or an ExportError saying what is not numeric."""
    try:
        number = float(ca.DM(value))
    except (NotImplementedError, RuntimeError, TypeError, ValueError):
        raise ExportError(f"{what} is not a numeric constant: {value}") from None
    if not np.isfinite(number):
        raise ExportError(f"{what} has no value")
    return number


def _descriptions(tree: modelica_ast.Tree, model_name: str) -> tuple[str, dict[str, str]]:
    """The model's own comment and each flattened symbol's comment, which pymoca's CasADi model drops."""
    flat = flatten(tree, modelica_ast.ComponentRef.from_string(model_name))
    cls = next(iter(flat.classes.values()))
    return cls.comment or "", {name: symbol.comment or "" for name, symbol in cls.symbols.items()}


def _resolve_parameters(model) -> tuple[list[ca.MX], list[Variable], list[ca.MX], list[ca.MX]]:
    """Split pymoca's parameters into free ones (numeric values, tunable in the FMU) and bound ones.

    Bound parameters (component parameters set by a modifier such as R = Ra) are substituted.
    A modifier whose right side has the modified component's own name (emf(Ke = Ke)) is mis-scoped by
    pymoca 0.12 into a self-reference; it is reported instead of silently giving a wrong model.
    """
    free_symbols, free, bound_symbols, bound_values = [], [], [], []
    for parameter in model.parameters:
        name = parameter.symbol.name()
        value = parameter.value
        if isinstance(value, ca.MX) and not value.is_constant():
            if value.is_symbolic() and value.name() == name:
                component, _, short = name.rpartition(".")
                raise ExportError(
                    f"modifier {component}({short} = {short}) binds '{name}' to itself: pymoca mis-scopes a "
                    f"modifier whose right side has the modified variable's name; rename one of them"
                )
            bound_symbols.append(parameter.symbol)
            bound_values.append(value)
        else:
            free_symbols.append(parameter.symbol)
            free.append(Variable(name, unit=getattr(parameter, "unit", "") or "",
                                 start=_number(value, f"parameter '{name}'")))
    return free_symbols, free, bound_symbols, bound_values


def _solve_linear_blocks(residual: ca.SX, unknowns: ca.SX, names: list[str]) -> ca.SX:
    """Solve residual(unknowns) = 0, linear in the unknowns, block by block in block-triangular order."""
    jacobian = ca.jacobian(residual, unknowns)
    if ca.depends_on(jacobian, unknowns):
        raise ExportError("the algebraic equations are nonlinear in the unknowns; only linear ones are supported")
    n = unknowns.numel()
    if residual.numel() != n:
        raise ExportError(f"the model is not balanced: {residual.numel()} equations for {n} unknowns")
    if ca.sprank(jacobian.sparsity()) < n:
        raise ExportError(
            "the equation system is structurally singular (an equation is empty or two define the same "
            "unknown); pymoca turns a modifier like armature(va = va) into the empty equation 0"
        )
    _, rowperm, colperm, rowblock, colblock, _, _ = jacobian.sparsity().btf()
    solution = [None] * n
    known = ca.SX(unknowns)  # unknowns already solved are replaced by their solution
    for block in range(len(rowblock) - 1):
        rows = rowperm[rowblock[block]:rowblock[block + 1]]
        cols = colperm[colblock[block]:colblock[block + 1]]
        block_unknowns = ca.vertcat(*[unknowns[c] for c in cols])
        block_residual = ca.vertcat(*[residual[r] for r in rows])
        block_residual = ca.substitute(block_residual, unknowns, known)
        a = ca.jacobian(block_residual, block_unknowns)
        b = ca.substitute(block_residual, block_unknowns, ca.SX.zeros(len(cols)))
        values = -b / a if len(cols) == 1 else ca.solve(a, -b)
        if len(cols) == 1 and a.is_zero():
            raise ExportError(f"cannot solve for '{names[cols[0]]}': its equation does not contain it")
        for c, value in zip(cols, ca.vertsplit(values)):
            solution[c] = value
            known[c] = value
    return ca.vertcat(*solution)


def load_model(path: str | Path, model_name: str) -> ExplicitModel:
    """Parse, flatten and bring `model_name` from the Modelica file at `path` into explicit form."""
    path = Path(path)
    try:
        source = path.read_text()
    except OSError as error:
        raise ExportError(f"cannot read Modelica file {path}: {error.strerror}") from None
    check_supported(source, path)
    try:
        tree = pymoca.parser.parse(source)
    except pymoca.parser.ModelicaSyntaxError as error:
        raise ExportError(f"{path}: Modelica syntax error: {error}") from None
    if tree is None:
        raise ExportError(f"{path}: pymoca could not parse the file")
    try:
        model = pymoca_generator.generate(tree, model_name)
        description, comments = _descriptions(tree, model_name)
    except Exception as error:  # pymoca raises bare Exceptions with a message
        raise ExportError(f"{path}: pymoca cannot flatten '{model_name}': {error}") from None

    free_symbols, parameters, bound_symbols, bound_values = _resolve_parameters(model)
    states = [v.symbol for v in model.states]
    derivatives = [v.symbol for v in model.der_states]
    algebraic = [v.symbol for v in model.alg_states]
    inputs = [v.symbol for v in model.inputs]
    unknowns_mx = derivatives + algebraic
    equations = ca.vertcat(*model.equations)
    # Bound parameters may refer to each other: substitute until none is left.
    for _ in range(len(bound_symbols) + 1):
        if not bound_symbols or not ca.depends_on(equations, ca.vertcat(*bound_symbols)):
            break
        equations = ca.substitute(equations, ca.vertcat(*bound_symbols), ca.vertcat(*bound_values))
    else:
        raise ExportError("parameter bindings form a cycle")

    # Move to SX: the explicit model is small and SX gives compact generated code.
    to_sx = ca.Function("residual", [ca.vertcat(*states), ca.vertcat(*inputs), ca.vertcat(*free_symbols),
                                     ca.vertcat(*unknowns_mx)], [equations]).expand()
    x = ca.SX.sym("x", len(states))
    u = ca.SX.sym("u", len(inputs))
    p = ca.SX.sym("p", len(free_symbols))
    w = ca.SX.sym("w", len(unknowns_mx))
    unknown_names = [s.name() for s in unknowns_mx]
    solved = _solve_linear_blocks(to_sx(x, u, p, w), w, unknown_names)

    output_names = list(model.outputs)
    index = {name: i for i, name in enumerate(unknown_names)}
    missing = [name for name in output_names if name not in index]
    if missing:
        raise ExportError(f"outputs {missing} are not algebraic variables of the flattened model")
    xdot = solved[: len(states)]
    y = ca.vertcat(*[solved[index[name]] for name in output_names])
    function = ca.Function("model", [x, u, p], [xdot, y], ["x", "u", "p"], ["xdot", "y"])

    def variable(v) -> Variable:
        name = v.symbol.name()
        start = v.start if not isinstance(v.start, ca.MX) else _number(v.start, f"start of '{name}'")
        return Variable(name, comments.get(name, ""), getattr(v, "unit", "") or "", float(start))

    alg_by_name = {v.symbol.name(): v for v in model.alg_states}
    for p_var in parameters:
        p_var.description = comments.get(p_var.name, "")
    return ExplicitModel(
        name=model_name,
        description=description,
        states=[variable(v) for v in model.states],
        inputs=[variable(v) for v in model.inputs],
        outputs=[Variable(n, comments.get(n, ""), getattr(alg_by_name[n], "unit", "") or "") for n in output_names],
        parameters=parameters,
        function=function,
        source_files=[path],
    )
