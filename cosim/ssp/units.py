"""SSP 1.0 unit conversion: a unit (ssc:Unit) is a power product of SI base units (ssc:BaseUnit's exponents)
with a factor and an offset, a value v in it being factor * v + offset in the base units (FMI 2.0's rule,
which SSP 1.0 takes over). Two units with the same exponents convert into each other (V into kV, degC into
K); units of different exponents do not (V into s is an error, not a conversion)."""

from __future__ import annotations

from dataclasses import dataclass

from cosim.errors import CosimError

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class Unit:
    """An SSP unit: its name, the exponents of BASE_UNITS, and factor and offset into them."""

    name: str
    exponents: tuple[int, ...] = (0,) * len(BASE_UNITS)
    factor: float = 1.0
    offset: float = 0.0

    def dimension(self) -> str:
        """The exponents as a product ('kg m2 s-3 A-1'; '1' for a unit without dimension)."""
        return " ".join(f"{b}{'' if e == 1 else e}" for b, e in zip(BASE_UNITS, self.exponents) if e) or "1"


def conversion(source: Unit, target: Unit) -> tuple[float, float]:
    """(factor, offset) such that a value in `target` is factor * (the value in `source`) + offset; a
    CosimError when the two units measure different quantities."""
    if source.exponents != target.exponents:
        raise CosimError(f"units '{source.name}' ({source.dimension()}) and '{target.name}' ({target.dimension()}) "
                         f"have different base-unit exponents: no conversion between them")
    # base = f_s v + o_s = f_t w + o_t  =>  w = (f_s / f_t) v + (o_s - o_t) / f_t
    return source.factor / target.factor, (source.offset - target.offset) / target.factor
