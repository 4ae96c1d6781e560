"""Modelica source -> explicit ODE with events in CasADi: the pipeline of the exporter.

pymoca parses and flattens (after the modifier scopes are mended, modifier_scope.py); flat_system.py
translates the flattened class into scalar equations with event relations and when-clauses;
aliases.py removes the alias equations connect() makes; index_reduction.py matches, reduces the index
and selects the states; the index-1 DAE left, linear in its unknowns block by block, is solved here in
block-triangular order (most blocks are 1x1), which keeps the generated C code small:
der(x) = f(x, u, p[, t, d, r]) and y = g(...), with t the time, d the discrete variables and r the event
relations held since the last event.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import pymoca.parser
from pymoca import ast as modelica_ast
from pymoca.tree import flatten

from cosim.errors import ExportError
from cosim.export.aliases import eliminate_aliases
from cosim.export.flat_system import REFUSED_OPERATORS, FlatSystem, ScalarVariable, translate
from cosim.export.index_reduction import check_structure, reduce_index
from cosim.export.modifier_scope import ALIAS_PREFIX, rescope_modifiers

#: Constructs this exporter refuses, found in the source so that the message has the line: a pattern and
#: what it is (the reason is in the README's table).
UNSUPPORTED = {
    r"\balgorithm\b": "algorithm section",
    r"\binitial\s+equation\b": "initial equation (custom initialization)",
    **{rf"\b{name}\s*\(": f"{name}() ({what})" for name, what in REFUSED_OPERATORS.items()},
}


@dataclass
class Variable:
    """A scalar of the exported model, with the metadata the FMU's modelDescription needs."""

    name: str
    description: str = ""
    unit: str = ""
    start: float | None = None
    minimum: float | None = None  # the declared bounds (None: none), which the modelDescription carries
    maximum: float | None = None
    exposed: bool = True  # False: kept in the FMU (an Integer or Boolean discrete state), not described
    output: bool = False


@dataclass
class Events:
    """What an FMU needs for events: the relations' event indicators, the when-clauses' conditions, and
    `update` (x, u, p, t, d, r, c) -> (x, d, r, c) that the event iteration repeats until nothing changes."""

    indicators: list[Variable]
    n_conditions: int
    update: ca.Function


@dataclass
class ExplicitModel:
    """der(x) = f(x, u, p), y = g(x, u, p), with f and g in one CasADi function (x, u, p) -> (xdot, y).

    A model with time, events or discrete variables has the function (x, u, p, t, d, r) -> (xdot, y, z)
    instead (`extended`): t the time, d the discrete variables, r the event relations held since the last
    event, z their event indicators; `events` then says how an event updates them.
    """

    name: str
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Variable]
    function: ca.Function
    source_files: list[Path] = field(default_factory=list)
    discrete: list[Variable] = field(default_factory=list)
    events: Events | None = None
    time_dependent: bool = False

    @property
    def extended(self) -> bool:
        return self.function.n_in() > 3

    def arguments(self) -> list[ca.SX]:
        """Symbolic arguments of `function`, in its order."""
        return [ca.SX.sym(name, self.function.size1_in(i)) for i, name in enumerate(self.function.name_in())]

    def output_dependencies(self) -> tuple[list[list[int]], list[list[int]]]:
        """Which states (first list) and inputs (second) each output and then each derivative depends on.

        Returned as (outputs, derivatives), each a list of index lists into states + inputs.
        """
        arguments = self.arguments()
        results = self.function(*arguments)
        xdot, y = results[0], results[1]
        knowns = ca.vertcat(arguments[0], arguments[1])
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


def _solve_linear_blocks(residual: ca.SX, unknowns: ca.SX, names: list[str], texts: list[str],
                         where: str) -> ca.SX:
    """Solve residual(unknowns) = 0 block by block in block-triangular order; each block must be linear in
    its own unknowns (it may depend on those of earlier blocks in any way)."""
    n = unknowns.numel()
    if residual.numel() != n:
        raise ExportError(f"{where}: the model is not balanced: {residual.numel()} equations for {n} unknowns")
    jacobian = ca.jacobian(residual, unknowns)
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
        if ca.depends_on(a, block_unknowns):
            raise ExportError(
                f"{where}: the equations {', '.join(repr(texts[r]) for r in rows)} are nonlinear in their "
                f"unknowns {', '.join(repr(names[c]) for c in cols)}; only algebraic systems linear in their "
                f"unknowns are supported")
        b = ca.substitute(block_residual, block_unknowns, ca.SX.zeros(len(cols)))
        values = -b / a if len(cols) == 1 else ca.solve(a, -b)
        for c, value in zip(cols, ca.vertsplit(values)):
            solution[c] = value
            known[c] = value
    return _column(solution)


def _parameters(system: FlatSystem) -> tuple[list[ca.SX], list[Variable], ca.SX, ca.SX]:
    """Free parameters (Real with a number: tunable in the FMU) and the substitution of all others.

    Bound parameters (set by an expression, R = Ra), constants and Integer or Boolean parameters (which
    can size arrays and loops) are substituted by their values.
    """
    free_symbols, free, bound_symbols, bound_values = [], [], [], []
    for variable in system.variables.values():
        if variable.kind not in ("parameter", "constant"):
            continue
        if variable.value is None:
            raise ExportError(f"{system.path}: parameter '{variable.name}' has no value")
        symbol = system.symbol(variable.name)
        value = ca.SX(variable.value)
        if variable.kind == "parameter" and variable.type == "Real" and value.is_constant() \
                and not variable.name.startswith(ALIAS_PREFIX):
            free_symbols.append(symbol)
            free.append(_described(system.path, variable, float(ca.evalf(value))))
        else:
            bound_symbols.append(symbol)
            bound_values.append(value)
    if not bound_symbols:
        return free_symbols, free, ca.SX(0, 1), ca.SX(0, 1)
    symbols, values = ca.vertcat(*bound_symbols), ca.vertcat(*bound_values)
    for _ in range(len(bound_symbols) + 1):  # bindings may refer to each other
        if not ca.depends_on(values, symbols):
            return free_symbols, free, symbols, values
        values = ca.substitute(values, symbols, values)
    raise ExportError(f"{system.path}: parameter bindings form a cycle")


def _described(path: Path, v: ScalarVariable, start: float | None = None, **extra) -> Variable:
    """A flat variable as the FMU describes it, with its comment, unit and declared bounds; a value outside
    its own bounds is refused (the FMU would contradict its description)."""
    low = -np.inf if v.minimum is None else v.minimum
    high = np.inf if v.maximum is None else v.maximum
    if low > high:
        raise ExportError(f"{path}: '{v.name}': its min {low:g} is above its max {high:g}")
    if start is not None and not low <= start <= high:
        what = "value" if v.kind == "parameter" else "start value"
        raise ExportError(f"{path}: '{v.name}': its {what} {start:g} lies outside its min {low:g} .. max {high:g}")
    return Variable(v.name, v.comment, v.unit, start, minimum=v.minimum, maximum=v.maximum, **extra)


def _column(items: list) -> ca.SX:
    """A column of SX, also when empty (vertcat of nothing is a DM)."""
    return ca.SX(ca.vertcat(*items)) if items else ca.SX(0, 1)


class _Substitution:
    """Replaces symbols by expressions, repeatedly, for chains of substitutions."""

    def __init__(self):
        self.old: list[ca.SX] = []
        self.new: list[ca.SX] = []

    def add(self, old: ca.SX, new: ca.SX) -> None:
        self.old += ca.vertsplit(old)
        self.new += ca.vertsplit(new)

    def __call__(self, expr: ca.SX) -> ca.SX:
        if not self.old:
            return ca.SX(expr)
        old, new = ca.vertcat(*self.old), ca.vertcat(*self.new)
        expr = ca.SX(expr)
        for _ in range(len(self.old) + 1):
            if not ca.depends_on(expr, old):
                return expr
            expr = ca.substitute(expr, old, new)
        raise ExportError("substitutions form a cycle")


def _explicit(system: FlatSystem) -> ExplicitModel:
    """The flat system solved for its derivatives and outputs, with its event functions."""
    free_symbols, parameters, bound, bound_values = _parameters(system)
    substitute = _Substitution()
    substitute.add(bound, bound_values)
    for equation in system.equations:
        equation.residual = substitute(equation.residual)
    variables = system.variables
    unknown_names = [v.name for v in variables.values() if v.kind == "variable"]
    check_structure(system, system.equations, unknown_names)  # names the equations as written
    remaining = set(unknown_names)
    aliases, alias_values = eliminate_aliases(system, remaining)
    reduced = reduce_index(system, system.equations, [v for v in unknown_names if v in remaining])

    unknowns = [system.symbol(*n) for n in reduced.unknowns]
    residual = _column([e.residual for e in reduced.equations])
    solution = _solve_linear_blocks(residual, _column(unknowns), [u.name() for u in unknowns],
                                    [e.text for e in reduced.equations], f"{system.path}: {system.name}")
    substitute.add(_column(unknowns), solution)
    substitute.add(aliases, alias_values)

    states = [system.symbol(*n) for n in reduced.states]
    state_set = set(reduced.states)
    xdot = [substitute(system.symbol(v, k + 1)) for v, k in reduced.states]
    inputs = [v for v in variables.values() if v.kind == "input"]
    discrete = [v for v in variables.values() if v.kind == "discrete"]
    for v in variables.values():
        if v.output and (v.type != "Real" or v.kind not in ("variable", "discrete")):
            raise ExportError(f"{system.path}: output '{v.name}' is a {v.type} {v.kind}; only Real variables "
                              f"can be outputs")
    outputs = [v for v in variables.values() if v.output and v.kind == "variable" and (v.name, 0) not in state_set]
    y = [substitute(system.symbol(v.name)) for v in outputs]

    x_v = _column(states)
    u_v = _column([system.symbol(v.name) for v in inputs])
    p_v = _column(free_symbols)
    d_v = _column([system.symbol(v.name) for v in discrete])
    r_v = _column([r.symbol for r in system.relations])
    t = system.time
    knowns = [x_v, u_v, p_v, t, d_v, r_v]
    z = [substitute(r.indicator) for r in system.relations]
    time_dependent = any(ca.depends_on(e, t) for e in xdot + y + z)
    extended = bool(time_dependent or discrete or system.relations or system.whens)
    names = ["x", "u", "p", "t", "d", "r"] if extended else ["x", "u", "p"]
    outputs_f = [_column(xdot), _column(y)]
    if extended:
        outputs_f.append(_column(z))
    _check_free(system, outputs_f, ca.vertcat(*knowns[:len(names)]))
    function = ca.Function("model", knowns[:len(names)], outputs_f, names,
                           ["xdot", "y", "z"][:len(outputs_f)])

    def variable(name: str, **extra) -> Variable:
        v = variables[name]
        return _described(system.path, v, v.start if v.start is not None else 0.0, **extra)

    events = None
    if extended and (system.relations or system.whens):
        events = _events(system, substitute, knowns, xdot, state_set, reduced.states, discrete)
    return ExplicitModel(
        name=system.name,
        description=system.description,
        states=[variable(v, output=variables[v].output) if k == 0 else Variable(s.name(), f"Derivative of {v}", "", 0.0)
                for s, (v, k) in zip(states, reduced.states)],
        inputs=[variable(v.name) for v in inputs],
        outputs=[_described(system.path, v) for v in outputs],
        parameters=parameters,
        function=function,
        source_files=[system.path],
        discrete=[variable(v.name, exposed=v.type == "Real", output=v.output) for v in discrete],
        events=events,
        time_dependent=time_dependent,
    )


def _check_free(system: FlatSystem, expressions: list[ca.SX], knowns: ca.SX) -> None:
    """Every symbol left must be an argument of the generated function."""
    allowed = {s.name() for s in ca.symvar(knowns)}
    for expr in expressions:
        for s in ca.symvar(expr):
            if s.name() not in allowed:
                raise ExportError(f"{system.path}: {system.name}: '{s.name()}' is left undetermined by the "
                                  f"equations")


#: How far ahead in time (relative to 1 + |t|) a relation is judged at an event: see _events.
EVENT_LOOKAHEAD = 1e-9


def _events(system: FlatSystem, substitute: _Substitution, knowns: list[ca.SX], xdot: list[ca.SX],
            state_set: set, states: list[tuple[str, int]], discrete) -> Events:
    """The event update: relations evaluated anew, when-conditions on their rising edge, then the
    assignments and reinit()s of the branches that fire, all from the values before the event.

    At a state event the integrator stops where an indicator is zero to its precision, on either side
    of the switch. A relation is therefore judged by its indicator a moment ahead, z + dt dz/dt with
    dt = 1e-9 (1 + |t|) and dz/dt along the states' derivatives and time: the side the model is moving
    to, so that the switch is taken once, whichever side the integrator stopped on (inputs' rates are
    not known to the FMU; a relation an input moves across still switches at its indicator's zero when
    the integrator stops past it)."""
    x, t = knowns[0], knowns[3]
    xdot_v = _column(xdot)
    lookahead = EVENT_LOOKAHEAD * (1 + ca.fabs(t))
    r_new = []
    for relation in system.relations:
        z = substitute(relation.indicator)
        rate = ca.jtimes(z, x, xdot_v) + ca.jacobian(z, t) if x.numel() else ca.jacobian(z, t)
        r_new.append(relation.holds(z + lookahead * rate))
    relation_symbols = [r.symbol for r in system.relations]
    branches = [b for when in system.whens for b in when]
    c_old = ca.SX.sym("c", len(branches))
    x_new = [system.symbol(v, k) for v, k in states]
    index = {name: i for i, name in enumerate(v for v, k in states if k == 0)}
    d_index = {v.name: i for i, v in enumerate(discrete)}
    d_new = [system.symbol(v.name) for v in discrete]
    c_new = []
    k = 0
    for when in system.whens:
        earlier = ca.SX(0)
        for branch in when:
            condition = substitute(branch.condition)
            if relation_symbols:
                condition = ca.substitute(condition, ca.vertcat(*relation_symbols), ca.vertcat(*r_new))
            c_new.append(condition)
            fire = ca.logic_and(ca.logic_and(condition, ca.logic_not(c_old[k])), ca.logic_not(earlier))
            earlier = ca.logic_or(earlier, fire)
            for name, value in branch.assignments:
                d_new[d_index[name]] = ca.if_else(fire, substitute(value), d_new[d_index[name]])
            for name, value in branch.reinits:
                if (name, 0) not in state_set:
                    raise ExportError(f"{system.path}: reinit({name}, ...): '{name}' is not a state of the "
                                      f"exported model")
                x_new[index[name]] = ca.if_else(fire, substitute(value), x_new[index[name]])
            k += 1
    arguments = knowns + [c_old]
    results = [_column(v) for v in (x_new, d_new, r_new, c_new)]
    _check_free(system, results, ca.vertcat(*arguments))
    update = ca.Function("update", arguments, results, ["x", "u", "p", "t", "d", "r", "c"],
                         ["x_new", "d_new", "r_new", "c_new"])
    indicators = [Variable(f"_event_indicator_{i + 1}", f"event indicator of {r.text}")
                  for i, r in enumerate(system.relations)]
    return Events(indicators, len(branches), update)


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
    rescope_modifiers(tree)
    try:
        flat = flatten(tree, modelica_ast.ComponentRef.from_string(model_name))
    except Exception as error:  # pymoca raises bare Exceptions with a message
        raise ExportError(f"{path}: pymoca cannot flatten '{model_name}': {error}") from None
    cls = next(iter(flat.classes.values()))
    return _explicit(translate(cls, model_name, path))
