"""pymoca's flattened Modelica class -> scalar CasADi equations, with the events Modelica defines.

We translate the flattened tree ourselves instead of using pymoca's CasADi generator, which has no
`when`, `pre()`, `reinit()` or event relations and keeps arrays as matrices. Here every array is scalarized
(`x[1]`, `A[2,1]`), `for` equations are unrolled, and every relation outside `noEvent()` becomes an
event relation (MLS 8.5): a symbol held constant while the integrator runs, with an event indicator
(left - right) that locates its switch. A when-clause keeps its condition (an expression of such
relations), its assignments to discrete variables and its reinit()s. Derivatives are symbols of their
own (`der(x)`, `der(der(x))` after index reduction), so that the structure of the DAE can be analysed.
"""

from __future__ import annotations

import itertools
import operator
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from pymoca import ast

from cosim.errors import ExportError

TIME = "time"
_COMPARISONS = {">": ca.gt, ">=": ca.ge, "<": ca.lt, "<=": ca.le}
_EQUALITIES = {"==": ca.eq, "<>": ca.ne, "!=": ca.ne}
_ELEMENTARY = {name: getattr(ca, name) for name in (
    "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "log", "log10", "sqrt")}
#: MLS 3.7.1: abs() and sign() are expanded into noEvent(...): they do not generate events.
_ELEMENTARY.update(abs=ca.fabs, sign=ca.sign)
_BINARY = {"atan2": ca.atan2, "min": ca.fmin, "max": ca.fmax}
#: Built-ins the exporter refuses, with the reason given to the user.
REFUSED_OPERATORS = {
    **{name: "an event-generating discontinuity of an Integer-valued function"
       for name in ("floor", "ceil", "integer", "div", "mod", "rem")},
    "delay": "a delay differential equation", "sample": "a clocked (time) event",
    "initial": "the initialization event", "terminal": "the terminal event",
    "edge": "a discrete-time operator", "change": "a discrete-time operator",
    "spatialDistribution": "a distributed-parameter operator", "cardinality": "a deprecated connection operator",
}


@dataclass
class ScalarVariable:
    """One scalar of the flattened model (an array element has its own, `x[2]`)."""

    name: str
    type: str  # Real, Integer or Boolean
    kind: str  # parameter, constant, input or variable
    order: int  # declaration order, which the FMU keeps
    output: bool = False
    start: float | None = None
    unit: str = ""
    comment: str = ""
    value: object = None  # a parameter's binding: a number or an expression (SX)
    minimum: float | None = None  # the declared min and max (None: none)
    maximum: float | None = None


@dataclass
class FlatEquation:
    """residual = 0, with the equation's source text for messages."""

    residual: ca.SX
    text: str


@dataclass
class Relation:
    """An event relation `left op right`: held while integrating, switched at an event."""

    symbol: ca.SX
    left: ca.SX
    op: str
    right: ca.SX
    text: str

    @property
    def indicator(self) -> ca.SX:
        """Positive where the relation holds, so that its zero is the switch."""
        return self.left - self.right if self.op in (">", ">=") else self.right - self.left

    def holds(self, indicator: ca.SX) -> ca.SX:
        """The relation's value from its indicator's value."""
        return indicator >= 0 if self.op in (">=", "<=") else indicator > 0


@dataclass
class WhenBranch:
    """One branch of a when-clause: taken when its condition becomes true (and no earlier branch is)."""

    condition: ca.SX
    text: str
    assignments: list[tuple[str, ca.SX]] = field(default_factory=list)
    reinits: list[tuple[str, ca.SX]] = field(default_factory=list)


@dataclass
class FlatSystem:
    """The flattened model as scalar equations in CasADi SX symbols."""

    name: str
    description: str
    path: Path
    variables: dict[str, ScalarVariable]
    equations: list[FlatEquation]
    relations: list[Relation]
    whens: list[list[WhenBranch]]
    time: ca.SX
    _symbols: dict[tuple[str, int], ca.SX] = field(default_factory=dict)
    _owners: dict[str, tuple[str, int]] = field(default_factory=dict)

    def symbol(self, name: str, order: int = 0) -> ca.SX:
        """The SX symbol of a variable (order 0) or of its order-th derivative, made on first use."""
        key = (name, order)
        if key not in self._symbols:
            label = name
            for _ in range(order):
                label = f"der({label})"
            self._symbols[key] = ca.SX.sym(label)
            self._owners[label] = key
        return self._symbols[key]

    def owner(self, symbol: ca.SX) -> tuple[str, int] | None:
        """(variable, derivative order) of a symbol, or None for time and relation symbols."""
        return self._owners.get(symbol.name())

    def time_derivative(self, expr: ca.SX, what: str) -> ca.SX:
        """d/dt of an expression: each variable's derivative, 1 for time, 0 for parameters, relations and
        discrete values (constant between events). An input has no derivative: ExportError."""
        symbols = ca.symvar(expr)
        if not symbols:
            return ca.SX.zeros(expr.shape)
        rates = []
        for s in symbols:
            owner = self.owner(s)
            if s.name() == TIME:
                rates.append(ca.SX(1))
            elif owner is None:
                rates.append(ca.SX(0))
            else:
                variable = self.variables[owner[0]]
                if variable.kind == "input":
                    raise ExportError(f"{self.path}: {what} must be differentiated, which needs the derivative "
                                      f"of the input '{variable.name}'; an FMU input has none")
                rates.append(self.symbol(owner[0], owner[1] + 1)
                             if variable.kind == "variable" and variable.type == "Real" else ca.SX(0))
        return ca.jtimes(expr, ca.vertcat(*symbols), ca.vertcat(*rates))


def element_name(name: str, index: tuple[int, ...]) -> str:
    """The scalarized name of an array element, `A[2,1]` (1-based, as in Modelica and FMI's structured
    names); the name itself for a scalar."""
    return name + (f"[{','.join(map(str, index))}]" if index else "")


def describe(node) -> str:
    """Modelica-like text of an expression or equation of pymoca's tree, for messages."""
    if isinstance(node, ast.Primary):
        return "true" if node.value is True else "false" if node.value is False else repr(node.value)
    if isinstance(node, ast.ComponentRef):
        text = node.name
        indices = [i for level in node.indices for i in level if i is not None]
        if indices:
            text += "[" + ", ".join(describe(i) for i in indices) + "]"
        return text + "".join("." + describe(c) for c in node.child)
    if isinstance(node, ast.Slice):
        return ":".join("" if _is_none(p) else describe(p) for p in (node.start, node.stop))
    if isinstance(node, ast.Array):
        return "{" + ", ".join(describe(v) for v in node.values) + "}"
    if isinstance(node, ast.IfExpression):
        parts = [f"if {describe(c)} then {describe(e)}" for c, e in zip(node.conditions, node.expressions)]
        return " else".join(parts) + f" else {describe(node.expressions[-1])}"
    if isinstance(node, ast.Expression):
        op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
        operands = [describe(o) for o in node.operands]
        if len(operands) == 2 and not op.isidentifier():
            return f"({operands[0]} {op} {operands[1]})"
        if len(operands) == 1 and op in ("-", "+", "not"):
            return f"{op}{'' if op != 'not' else ' '}{operands[0]}"
        return f"{op}({', '.join(operands)})"
    if isinstance(node, ast.Equation):
        return f"{describe(node.left)} = {describe(node.right)}"
    if isinstance(node, ast.Function):
        return f"{node.name}({', '.join(describe(a) for a in node.arguments)})"
    return type(node).__name__


class _Translator:
    """Walks the flattened class once: variables first, then the equations."""

    def __init__(self, cls: ast.Class, name: str, path: Path):
        self.cls = cls
        self.path = path
        self.system = FlatSystem(name, cls.comment or "", path, {}, [], [], [], ca.SX.sym(TIME))
        self.shapes: dict[str, tuple[int, ...]] = {}
        self.relation_index: dict[str, Relation] = {}
        self.discrete: set[str] = set()

    def fail(self, message: str) -> ExportError:
        return ExportError(f"{self.path}: {message}")

    # ---- variables ----

    def integer(self, node, env: dict) -> int:
        value = self.expression(node, env, events=False)
        value = _constant(ca.substitute(value, *self.parameter_values()), lambda: describe(node))
        if value != int(value):
            raise self.fail(f"'{describe(node)}' is not an integer")
        return int(value)

    def parameter_values(self) -> tuple[ca.SX, ca.SX]:
        """(symbols, values) of every parameter with a value, for evaluating structural expressions."""
        symbols, values = [], []
        for variable in self.system.variables.values():
            if variable.kind in ("parameter", "constant") and variable.value is not None:
                symbols.append(self.system.symbol(variable.name))
                values.append(variable.value)
        if not symbols:
            return ca.SX(0, 1), ca.SX(0, 1)
        symbols_v, values_v = ca.vertcat(*symbols), ca.vertcat(*values)
        for _ in range(len(symbols) + 1):  # bindings may refer to each other
            if not ca.depends_on(values_v, symbols_v):
                break
            values_v = ca.substitute(values_v, symbols_v, values_v)
        return symbols_v, values_v

    def declare(self) -> None:
        symbols = sorted(self.cls.symbols.values(), key=lambda s: s.order)
        for order, symbol in enumerate(symbols):
            type_name = symbol.type.name if isinstance(symbol.type, ast.ComponentRef) else str(symbol.type)
            if type_name not in ("Real", "Integer", "Boolean"):
                raise self.fail(f"variable '{symbol.name}' has type {type_name}; only Real, Integer and Boolean "
                                f"variables are supported")
            prefixes = set(symbol.prefixes)
            kind = ("constant" if "constant" in prefixes else "parameter" if "parameter" in prefixes else
                    "input" if "input" in prefixes else "variable")
            if kind == "input" and type_name != "Real":
                raise self.fail(f"input '{symbol.name}' is {type_name}; only Real inputs are supported")
            shape = tuple(self.integer(d, {}) for level in symbol.dimensions for d in level
                          if not (isinstance(d, ast.Primary) and d.value is None))
            self.shapes[symbol.name] = shape
            unit = symbol.unit.value if isinstance(symbol.unit, ast.Primary) else None
            for index in itertools.product(*(range(1, n + 1) for n in shape)):
                scalar = element_name(symbol.name, index)
                self.system.variables[scalar] = ScalarVariable(
                    scalar, type_name, kind, order, output="output" in prefixes, unit=unit or "",
                    comment=symbol.comment or "")
            if kind in ("parameter", "constant") and type_name != "Real":  # may size what follows
                self.bind(symbol, shape, "value", lambda v, x: setattr(v, "value", x))
        for symbol in symbols:
            if set(symbol.prefixes) & {"parameter", "constant"} and symbol.type.name == "Real":
                self.bind(symbol, self.shapes[symbol.name], "value", lambda v, x: setattr(v, "value", x))
        for symbol in symbols:  # starts and bounds may refer to parameters declared after the variable
            if "parameter" not in symbol.prefixes and "constant" not in symbol.prefixes:
                self.bind(symbol, self.shapes[symbol.name], "start", self.set_start)
            for attribute, bound in (("min", "minimum"), ("max", "maximum")):
                self.bind(symbol, self.shapes[symbol.name], attribute,
                          lambda v, x, bound=bound: setattr(v, bound, self.evaluate(x, f"the {bound} of '{v.name}'")))

    def evaluate(self, value: ca.SX, what: str) -> float:
        """An attribute's expression as a number, its parameters replaced by their values."""
        return _constant(ca.substitute(value, *self.parameter_values()), lambda: what)

    def set_start(self, variable: ScalarVariable, value: ca.SX) -> None:
        variable.start = self.evaluate(value, f"the start value of '{variable.name}'")

    def bind(self, symbol: ast.Symbol, shape: tuple[int, ...], attribute: str, store) -> None:
        node = getattr(symbol, attribute)
        if isinstance(node, ast.Primary) and node.value is None:
            return
        value = self.expression(node, {}, events=False)
        values = np.broadcast_to(_as_array(value), shape) if shape else [value]
        if shape and _shape(value) not in ((), shape):
            raise self.fail(f"the {attribute} of '{symbol.name}' has shape {_shape(value)}, not {shape}")
        names = [element_name(symbol.name, i) for i in itertools.product(*(range(1, n + 1) for n in shape))]
        for name, element in zip(names, _elements(values) if shape else values):
            store(self.system.variables[name], ca.SX(element))

    # ---- expressions ----

    def reference(self, node: ast.ComponentRef, env: dict, order: int = 0):
        if node.child:
            raise self.fail(f"unresolved reference '{describe(node)}'")
        if node.name in env and order == 0:
            return ca.SX(env[node.name])
        if node.name == TIME and order == 0:
            return self.system.time
        if node.name not in self.shapes:
            raise self.fail(f"unknown variable '{node.name}'")
        shape = self.shapes[node.name]
        indices = [i for level in node.indices for i in level if i is not None]
        if len(indices) > len(shape):
            raise self.fail(f"'{describe(node)}' has more indices than '{node.name}' has dimensions")
        ranges = []
        for k, n in enumerate(shape):
            if k >= len(indices):
                ranges.append(list(range(1, n + 1)))
            elif isinstance(indices[k], ast.Slice):
                s = indices[k]
                start = 1 if _is_none(s.start) else self.integer(s.start, env)
                stop = n if _is_none(s.stop) else self.integer(s.stop, env)
                ranges.append(list(range(start, stop + 1, self.integer(s.step, env))))
            else:
                ranges.append(self.integer(indices[k], env))
        scalar_shape = [len(r) for r in ranges if isinstance(r, list)]
        elements = []
        for index in itertools.product(*(r if isinstance(r, list) else [r] for r in ranges)):
            if any(not 1 <= i <= n for i, n in zip(index, shape)):
                raise self.fail(f"index {list(index)} of '{describe(node)}' is out of bounds {list(shape)}")
            name = element_name(node.name, index)
            elements.append(self.system.symbol(name, order))
        if not scalar_shape:
            return elements[0]
        return _stack(elements).reshape(scalar_shape)

    def expression(self, node, env: dict, events: bool):
        """SX (a scalar) or an object array of SX; `events`: relations become event relations."""
        if isinstance(node, ast.Primary):
            if isinstance(node.value, bool):
                return ca.SX(float(node.value))
            if isinstance(node.value, (int, float)):
                return ca.SX(float(node.value))
            raise self.fail(f"unsupported literal {node.value!r}")
        if isinstance(node, ast.ComponentRef):
            return self.reference(node, env)
        if isinstance(node, ast.Array):
            return _stack([self.expression(v, env, events) for v in node.values])
        if isinstance(node, ast.IfExpression):
            result = self.expression(node.expressions[-1], env, events)
            for condition, value in reversed(list(zip(node.conditions, node.expressions))):
                c = self.expression(condition, env, events)
                result = _elementwise(lambda a, b: ca.if_else(c, a, b), self.expression(value, env, events),
                                      result)
            return result
        if isinstance(node, ast.Expression):
            return self.operation(node, env, events)
        raise self.fail(f"unsupported expression {describe(node)}")

    def operation(self, node: ast.Expression, env: dict, events: bool):
        op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
        operands = node.operands
        if op == "der":
            return self.derivative(operands[0], env)
        if op == "pre":
            if not isinstance(operands[0], ast.ComponentRef):
                raise self.fail(f"pre() of an expression: {describe(node)}")
            return self.reference(operands[0], env)
        if op == "noEvent":
            return self.expression(operands[0], env, False)
        if op == "smooth":
            return self.expression(operands[1], env, events)
        if op in REFUSED_OPERATORS:
            raise self.fail(f"unsupported Modelica construct: {op}() ({REFUSED_OPERATORS[op]}) in {describe(node)}")
        if op == "size":
            shape = _shape(self.expression(operands[0], env, events))
            return ca.SX(float(shape[self.integer(operands[1], env) - 1]))
        if op in ("zeros", "ones"):
            return np.broadcast_to(_as_array(ca.SX(float(op == "ones"))),
                                   tuple(self.integer(o, env) for o in operands)).copy()
        if op == "fill":
            value = self.expression(operands[0], env, events)
            return np.broadcast_to(_as_array(value), tuple(self.integer(o, env) for o in operands[1:])).copy()
        args = [self.expression(o, env, events) for o in operands]
        if op == "sum":
            return ca.SX(sum(_elements(args[0]), ca.SX(0)))
        if op in _COMPARISONS:
            if events and not any(_ndim(a) for a in args) and not self.constant_in_time(args):
                return self.relation(node, args[0], op, args[1])
            return _elementwise(_COMPARISONS[op], *args)
        if op in _EQUALITIES:
            return _elementwise(_EQUALITIES[op], *args)
        if op == "and":
            return _elementwise(ca.logic_and, *args)
        if op == "or":
            return _elementwise(ca.logic_or, *args)
        if op == "not":
            return _elementwise(ca.logic_not, *args)
        if op in _ELEMENTARY and len(args) == 1:
            return _elementwise(_ELEMENTARY[op], args[0])
        if op in _BINARY and len(args) == 2:
            return _elementwise(_BINARY[op], *args)
        if op in ("-", "+") and len(args) == 1:
            return _elementwise(operator.neg if op == "-" else operator.pos, args[0])
        if op in ("+", "-", ".+", ".-", ".*", "./", "/", ".^") and len(args) == 2:
            function = {"+": operator.add, "-": operator.sub, ".*": operator.mul, "./": operator.truediv,
                        "/": operator.truediv, ".^": lambda a, b: a ** b}[op.lstrip(".") if op in (".+", ".-")
                                                                           else op]
            return _elementwise(function, *args)
        if op == "*" and len(args) == 2:
            a, b = args
            if _ndim(a) and _ndim(b):
                return _simplify(np.dot(a, b))
            return _elementwise(operator.mul, a, b)
        if op == "^" and len(args) == 2:
            return _elementwise(lambda a, b: a ** b, *args)
        raise self.fail(f"unsupported operator or function '{op}' in {describe(node)}")

    def constant_in_time(self, values: list[ca.SX]) -> bool:
        """Depends on parameters and constants only: a relation of these needs no event."""
        for value in values:
            for s in ca.symvar(ca.SX(value)):
                owner = self.system.owner(s)
                if owner is None or self.system.variables[owner[0]].kind not in ("parameter", "constant"):
                    return False
        return True

    def derivative(self, operand, env: dict):
        if isinstance(operand, ast.ComponentRef) and operand.name in self.shapes:
            value = self.reference(operand, env, order=1)
            for s in _elements(value):
                owner = self.system.owner(s)
                variable = self.system.variables[owner[0]]
                if variable.kind != "variable" or variable.type != "Real":
                    raise self.fail(f"der({owner[0]}): only Real variables have derivatives "
                                    f"(it is a {variable.type} {variable.kind})")
            return value
        value = self.expression(operand, env, events=False)
        return _elementwise(lambda e: self.system.time_derivative(e, f"der({describe(operand)})"), value)

    def relation(self, node, left: ca.SX, op: str, right: ca.SX) -> ca.SX:
        key = f"{left} {op} {right}"
        if key not in self.relation_index:
            symbol = ca.SX.sym(f"$r{len(self.relation_index) + 1}")
            relation = Relation(symbol, ca.SX(left), op, ca.SX(right), describe(node))
            self.relation_index[key] = relation
            self.system.relations.append(relation)
        return self.relation_index[key].symbol

    # ---- equations ----

    def equations(self, nodes, env: dict, where: str = "") -> None:
        for node in nodes:
            if isinstance(node, ast.Equation):
                self.equation(node, env, where)
            elif isinstance(node, ast.ForEquation):
                self.for_equation(node, env, where)
            elif isinstance(node, ast.IfEquation):
                self.if_equation(node, env, where)
            elif isinstance(node, ast.WhenEquation):
                self.when_equation(node, env)
            elif isinstance(node, ast.Function) and node.name == "assert":
                continue  # assertions check, they do not define anything
            elif isinstance(node, ast.Function):
                raise self.fail(f"{node.name}() outside a when-clause: {describe(node)}")
            else:
                raise self.fail(f"unsupported equation {describe(node)}")

    def residuals(self, node: ast.Equation, env: dict) -> list[ca.SX]:
        left = self.expression(node.left, env, events=True)
        right = self.expression(node.right, env, events=True)
        if _shape(left) != _shape(right) and _ndim(left) and _ndim(right):
            raise self.fail(f"the sides of '{describe(node)}' have shapes {_shape(left)} and {_shape(right)}")
        return [ca.SX(r) for r in _elements(_elementwise(operator.sub, left, right))]

    def equation(self, node: ast.Equation, env: dict, where: str) -> None:
        text = describe(node) + where
        for residual in self.residuals(node, env):
            self.system.equations.append(FlatEquation(residual, text))

    def for_equation(self, node: ast.ForEquation, env: dict, where: str) -> None:
        if len(node.indices) != 1:
            raise self.fail("a for-equation with several indices; nest the loops instead")
        index = node.indices[0]
        values = self.range(index.expression, env)
        for value in values:
            inner = dict(env, **{index.name: float(value)})
            self.equations(node.equations, inner, f"{where} ({index.name} = {value})")

    def range(self, node, env: dict) -> list[int]:
        if isinstance(node, ast.Slice):
            return list(range(self.integer(node.start, env), self.integer(node.stop, env) + 1,
                              self.integer(node.step, env)))
        values = self.expression(node, env, events=False)
        return [int(_constant(ca.substitute(ca.SX(v), *self.parameter_values()), lambda: describe(node)))
                for v in _elements(values)]

    def if_equation(self, node: ast.IfEquation, env: dict, where: str) -> None:
        blocks = []
        for block in node.blocks:
            start = len(self.system.equations)
            self.equations(block, env, where)
            blocks.append(self.system.equations[start:])
            del self.system.equations[start:]
        if len({len(b) for b in blocks}) != 1:
            raise self.fail(f"the branches of an if-equation have {[len(b) for b in blocks]} equations; "
                            f"each branch must have as many")
        conditions = [self.expression(c, env, events=True) for c in node.conditions if c is not True]
        if len(conditions) != len(blocks) - 1:
            raise self.fail("an if-equation without an else-branch")
        for k in range(len(blocks[0])):
            residual = blocks[-1][k].residual
            for condition, block in reversed(list(zip(conditions, blocks))):
                residual = ca.if_else(condition, block[k].residual, residual)
            texts = " | ".join(b[k].text for b in blocks)
            self.system.equations.append(FlatEquation(residual, f"if-equation: {texts}"))

    def when_equation(self, node: ast.WhenEquation, env: dict) -> None:
        branches = []
        for condition, block in zip(node.conditions, node.blocks):
            value = self.expression(condition, env, events=True)
            if _ndim(value):
                raise self.fail(f"a when-condition that is an array: {describe(condition)}")
            branch = WhenBranch(ca.SX(value), describe(condition))
            for item in block:
                if isinstance(item, ast.Function) and item.name == "reinit":
                    target = item.arguments[0]
                    if not isinstance(target, ast.ComponentRef):
                        raise self.fail(f"reinit() of an expression: {describe(item)}")
                    state = self.reference(target, env)
                    branch.reinits.append((self.system.owner(state)[0],
                                           ca.SX(self.expression(item.arguments[1], env, events=False))))
                elif isinstance(item, ast.Equation) and isinstance(item.left, ast.ComponentRef):
                    targets = _elements(self.reference(item.left, env))
                    values = _elements(np.broadcast_to(_as_array(
                        self.expression(item.right, env, events=False)), _shape(targets)))
                    for target, value in zip(targets, values):
                        name = self.system.owner(target)[0]
                        self.discrete.add(name)
                        branch.assignments.append((name, ca.SX(value)))
                elif isinstance(item, ast.Function) and item.name in ("assert", "terminate"):
                    raise self.fail(f"unsupported Modelica construct: {item.name}() in a when-clause")
                else:
                    raise self.fail(f"unsupported equation in a when-clause: {describe(item)} (only "
                                    f"'variable = expression' and reinit() are supported)")
            branches.append(branch)
        self.system.whens.append(branches)


def _as_array(value) -> np.ndarray:
    """An object array of SX (0-d for a scalar), built without numpy looking into the SX."""
    if isinstance(value, np.ndarray):
        return value
    array = np.empty((), dtype=object)
    array[()] = value
    return array


def _stack(values: list) -> np.ndarray:
    """Scalars or equally shaped arrays as one array with a new first axis."""
    shapes = {_shape(v) for v in values}
    if len(shapes) != 1:
        raise ExportError(f"an array literal with elements of shapes {sorted(shapes)}")
    out = np.empty((len(values),) + shapes.pop(), dtype=object)
    for i, v in enumerate(values):
        out[i] = v
    return out


def _shape(value) -> tuple[int, ...]:
    """The shape of an object array of SX, () for a scalar (numpy must not look into an SX)."""
    return value.shape if isinstance(value, np.ndarray) else ()


def _ndim(value) -> int:
    return len(_shape(value))


def _elements(value) -> list:
    """The SX scalars of a value, in row-major order."""
    return list(value.ravel()) if isinstance(value, np.ndarray) else [value]


def _is_none(node) -> bool:
    return isinstance(node, ast.Primary) and node.value is None


def _constant(value: ca.SX, what) -> float:
    value = ca.SX(value)
    if not value.is_constant():
        raise ExportError(f"{what()} is not a constant: it depends on {', '.join(s.name() for s in ca.symvar(value))}")
    number = float(ca.evalf(value))
    if not np.isfinite(number):
        raise ExportError(f"{what()} has no finite value")
    return number


def _simplify(value):
    return ca.SX(value) if _ndim(value) == 0 else value


def _elementwise(function, *args):
    """function applied to SX scalars or, broadcast, to object arrays of them."""
    if not any(_ndim(a) for a in args):
        return function(*args)
    arrays = np.broadcast_arrays(*[_as_array(a) for a in args])
    out = np.empty(arrays[0].shape, dtype=object)
    for index in np.ndindex(out.shape):
        out[index] = function(*(a[index] for a in arrays))
    return out


def translate(cls: ast.Class, name: str, path: Path) -> FlatSystem:
    """The flattened class `cls` (pymoca's flatten) as a FlatSystem."""
    translator = _Translator(cls, name, path)
    translator.declare()
    translator.equations(cls.equations, {})
    if cls.initial_equations:
        raise translator.fail("unsupported Modelica construct: initial equation (custom initialization)")
    for name in translator.discrete:
        translator.system.variables[name].kind = "discrete"
    return translator.system
