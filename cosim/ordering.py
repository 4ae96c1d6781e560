"""Which slave steps first (Gauss-Seidel order) and whether direct feedthrough closes an algebraic loop.

A connection src.y -> dst.u *binds* when some output of dst depends directly on u: dst's outputs at t+h
then need u at t+h, so src must step before dst. Into an input without feedthrough (a plant's actuator
input, say) the consumer preferably steps first: it then holds the producer's value from the start of the
step over [t, t+h], the zero-order hold of a sampled signal, as a DAC holds its code. Preferences give way
where they would close a cycle. So a digital loop plant -> ADC -> controller -> DAC -> plant steps the plant
first, then each converter and the controller on fresh values, exactly as the sampled hardware does.
A cycle of feedthrough through connections (y -> u -> y') is an algebraic loop, which a non-iterative
master cannot solve: it is reported with its variables.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import CosimError
from cosim.slaves.base import Causality, Slave


@dataclass(frozen=True)
class Connection:
    """The value of `source.output` is copied to `target.input` at every communication point."""

    source: str
    output: str
    target: str
    input: str

    def __str__(self) -> str:
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


class AlgebraicLoopError(CosimError):
    """Direct-feedthrough slaves are connected in a cycle."""


def _binding(slaves: Mapping[str, Slave], connection: Connection) -> bool:
    target = slaves[connection.target]
    return any(connection.input in target.feedthrough(y) for y in target.names(Causality.OUTPUT))


def find_algebraic_loop(slaves: Mapping[str, Slave], connections: Sequence[Connection]) -> list[str] | None:
    """The variables of one algebraic loop ('slave.variable', in cycle order), or None when there is none."""
    edges: dict[str, list[str]] = {}
    for c in connections:
        edges.setdefault(f"{c.source}.{c.output}", []).append(f"{c.target}.{c.input}")
    for name, slave in slaves.items():
        for output in slave.names(Causality.OUTPUT):
            for u in slave.feedthrough(output):
                edges.setdefault(f"{name}.{u}", []).append(f"{name}.{output}")
    state: dict[str, int] = {}  # 1 on the DFS path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in edges.get(node, []):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in list(edges):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def check_no_algebraic_loop(slaves: Mapping[str, Slave], connections: Sequence[Connection]) -> None:
    cycle = find_algebraic_loop(slaves, connections)
    if cycle:
        raise AlgebraicLoopError("algebraic loop between direct-feedthrough slaves: " + " -> ".join(cycle))


def _strongly_connected(nodes: list[str], edges: set[tuple[str, str]]) -> list[list[str]]:
    """Tarjan's strongly connected components, each in declaration order, sinks first."""
    successors = {n: [b for a, b in edges if a == n] for n in nodes}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in successors[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            components.append(sorted(component, key=nodes.index))

    for node in nodes:
        if node not in index:
            visit(node)
    return components


def gauss_seidel_order(slaves: Mapping[str, Slave], connections: Sequence[Connection]) -> list[str]:
    """Slaves in stepping order: binding connections producer first, the others consumer first.

    Preferences are given up only inside a cycle of constraints (a strongly connected component); the
    components themselves follow every constraint between them.
    """
    names = list(slaves)
    binding = {(c.source, c.target) for c in connections if c.source != c.target and _binding(slaves, c)}
    preferred = {(c.target, c.source) for c in connections
                 if c.source != c.target and (c.source, c.target) not in binding} - binding
    constraints = binding | preferred
    order: list[str] = []
    for component in reversed(_strongly_connected(names, constraints)):  # sources first
        remaining = list(component)
        while remaining:
            def ready(edges: set[tuple[str, str]]) -> list[str]:
                return [n for n in remaining if not any((s, n) in edges for s in remaining if s != n)]

            chosen = (ready(constraints) or ready(binding) or remaining)[0]
            order.append(chosen)
            remaining.remove(chosen)
    return order
