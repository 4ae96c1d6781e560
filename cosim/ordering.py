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


def gauss_seidel_order(slaves: Mapping[str, Slave], connections: Sequence[Connection]) -> list[str]:
    """Slaves in stepping order: binding connections producer first, the others consumer first where that
    closes no cycle."""
    names = list(slaves)
    binding = {(c.source, c.target) for c in connections if c.source != c.target and _binding(slaves, c)}
    preferred = {(c.target, c.source) for c in connections
                 if c.source != c.target and (c.source, c.target) not in binding} - binding
    order: list[str] = []
    remaining = set(names)
    while remaining:
        def ready(ignore_preferred: bool) -> list[str]:
            return [n for n in names if n in remaining and not any(
                (s, n) in binding or (not ignore_preferred and (s, n) in preferred) for s in remaining if s != n)]

        candidates = ready(False) or ready(True) or [n for n in names if n in remaining]
        order.append(candidates[0])
        remaining.remove(candidates[0])
    return order
