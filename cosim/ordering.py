"""Which slave steps first (Gauss-Seidel order), which connections pass fresh values, and whether direct
feedthrough closes an algebraic loop.

A connection src.y -> dst.u *binds* when some output of dst depends directly on u: dst's outputs at t+h
then need u at t+h, so src steps before dst and the value is handed over after src's step (fresh). Every
other connection, into an input without feedthrough (a plant's actuator input, say), hands over the value
at the start of the consumer's step, held over it: the zero-order hold of a sampled signal, as a DAC holds
its code. That is decided per connection, so one producer can feed a plant's feedthrough input fresh and
its actuator input held, in the same step. A digital loop plant -> ADC -> controller -> DAC -> plant thus
steps the plant first, then each converter and the controller on fresh values, exactly as the sampled
hardware does. The order depends only on the declaration order of slaves and connections (no hashing).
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
    """The value of `source.output` is copied to `target.input` at every communication point, as
    `factor * value + offset` (SSP's linear transformation and unit conversion; 1 and 0 copy it unchanged)."""

    source: str
    output: str
    target: str
    input: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def identity(self) -> bool:
        """Whether the value is copied unchanged."""
        return self.factor == 1.0 and self.offset == 0.0

    def __str__(self) -> str:
        mapped = "" if self.identity else f" (x {self.factor:g} + {self.offset:g})"
        return f"{self.source}.{self.output} -> {self.target}.{self.input}{mapped}"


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
    """Slaves in stepping order: over binding connections the producer first, otherwise declaration order.

    Binding connections can form a cycle between slaves without an algebraic loop between variables (A.y1
    feeds B's feedthrough input, B's other output feeds A's); the first declared slave of such a cycle then
    steps first and the connection into it passes the held value (see `fresh_connections`). A slave fed by
    the cycle waits for it, wherever it is declared.
    """
    binding = [(c.source, c.target) for c in connections if c.source != c.target and _binding(slaves, c)]
    remaining, order = list(slaves), []
    while remaining:
        # Next: the first declared slave whose producers (direct or not) all also depend on it, i.e. lie on a
        # cycle with it; without cycles, a slave whose producers have all stepped.
        chosen = next(n for n in remaining
                      if _reachable(n, binding, remaining, upstream=True) <= _reachable(n, binding, remaining))
        order.append(chosen)
        remaining.remove(chosen)
    return order


def _reachable(start: str, edges: Sequence[tuple[str, str]], among: Sequence[str], upstream: bool = False) -> set[str]:
    """The slaves of `among` that `start` feeds over `edges` (those that feed it, upstream), and itself."""
    found, frontier = {start}, [start]
    while frontier:
        node = frontier.pop()
        for source, target in edges:
            before, after = (target, source) if upstream else (source, target)
            if before == node and after in among and after not in found:
                found.add(after)
                frontier.append(after)
    return found


def fresh_connections(slaves: Mapping[str, Slave], connections: Sequence[Connection],
                      order: Sequence[str]) -> list[bool]:
    """Per connection: True when it binds and its producer steps before its consumer, so the consumer takes
    the value after the producer's step; False when the consumer holds the value from the start of its step."""
    position = {name: i for i, name in enumerate(order)}
    return [c.source != c.target and _binding(slaves, c) and position[c.source] < position[c.target]
            for c in connections]
