"""What the Co-Simulation FMU's solver needs from the model: its state matrix A(u, p), and the check that
the model is affine in its states.

A co-simulation master holds an FMU's inputs (and tunable parameters) over a communication step. For
der(x) = A(u, p) x + c(u, p) the step with held u and p is then exact,
x(t + h) = x + Gamma f(x, u, p) with Gamma = integral_0^h e^{A s} ds: no truncation error at any step,
only rounding, so the FMU needs neither a tolerance nor an order, and a step costs one evaluation of the
model and one matrix-vector product. The plant is such a model (its state matrix depends on the input
v_grid, through the transformer's v_grid * phi, and on the fault parameters). templates/zero_order_hold.h
computes Gamma in C with a Pade scaling-and-squaring exponential whenever A or the step changes.

A model whose derivatives are not affine in its states would need an implicit fixed-step method instead;
it is refused with its first nonlinear derivative named (it can still be exported as Model Exchange), and
so is a model with events, discrete variables or time in its equations: a step of a fixed length would
pass over an event, and time is not held.
"""

from __future__ import annotations

import casadi as ca

from cosim.errors import ExportError
from cosim.export.modelica import ExplicitModel, Variable

#: The FMU's parameter for the longest step of the discretization (FMI variability fixed). The
#: discretization is exact at any step, so it moves only rounding and where Gamma is recomputed; a
#: communication step longer than it is cut into equal steps. 0 takes one step per communication step.
SOLVER_STEP = Variable("solver_step", "Longest internal step (s) of the exact zero-order-hold discretization: "
                                      "a longer communication step is cut into equal steps; 0 takes one step",
                       "s", 0.005, minimum=0.0)


def state_matrix(model: ExplicitModel, name: str) -> ca.Function:
    """The function (u, p) -> A = d der(x) / dx, dense. ExportError when A depends on the states, or when a
    model variable has the solver parameter's name."""
    reason = ("it has events (if-expressions, relations or when-clauses), which a fixed step would pass "
              "over" if model.events else "it has discrete variables" if model.discrete else
              "it depends on time, so its inputs are not all held over a step" if model.extended else None)
    if reason:
        raise ExportError(f"{model.name} cannot be exported as Co-Simulation: {reason}; the exact "
                          f"zero-order-hold step needs der(x) = A(u, p) x + c(u, p); export it as Model Exchange")
    x = ca.SX.sym("x", len(model.states))
    u = ca.SX.sym("u", len(model.inputs))
    p = ca.SX.sym("p", len(model.parameters))
    xdot, _ = model.function(x, u, p)
    a = ca.jacobian(xdot, x)
    nonlinear = [state.name for i, state in enumerate(model.states) if ca.depends_on(a[i, :], x)]
    if nonlinear:
        raise ExportError(
            f"{model.name} cannot be exported as Co-Simulation: der({nonlinear[0]}) is not affine in the states, "
            f"and the exact zero-order-hold step needs der(x) = A(u, p) x + c(u, p); export it as Model Exchange")
    clash = [v.name for v in model.states + model.inputs + model.outputs + model.parameters
             if v.name == SOLVER_STEP.name]
    if clash:
        raise ExportError(f"{model.name} has a variable named '{SOLVER_STEP.name}', the Co-Simulation FMU's "
                          f"solver parameter; rename it")
    return ca.Function(name, [u, p], [ca.densify(a)], ["u", "p"], ["A"])
