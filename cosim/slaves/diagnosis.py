"""Online fault diagnosis as a slave: the trained random forest applied to the identified model.

Inputs: the identification outputs the model's feature definition reads (e.g. `a1`, ..., `b4`, `gain`),
connected from an arx-identification slave of the same orders and settings as the training data's; the
definition makes them its feature vector (the relative features divide B by the gain), and a step whose
vector is not finite classifies nothing (the outputs hold). Outputs: `class` (the
class of Table 5 the forest finds most probable, or 0, undecided: before the first diagnosis, and while no
class reaches `min_probability`) and `probability` (the forest's share of votes for the most probable
class). It classifies every `every` seconds from `after` on (an identification needs time to converge),
averaging the probabilities of the last `average_of` classifications, which damps the noise of a model
identified online. After a fault the identified model is for a while a blend of the plant before and
after, which no class describes; the threshold keeps such blends from being reported as a third class.
With `settle` > 0 or `fault_after_reset` the slave also reads the identification's `resets` (connect it).
When the count changes (the identification detected a change of the plant and restarted its model) and
`settle` > 0, the votes are cleared and the class is 0 for `settle` seconds, while the restarted model is too
young to name a class. With `fault_after_reset`, a fault is named only after such a reset since healthy was
last named (until then the outputs hold): before it, the drifting model can look like another fault.
"""

from __future__ import annotations

import numpy as np

from cosim.diagnosis.model_file import load_model
from cosim.diagnosis.votes import Naming, VoteAverage
from cosim.errors import CosimError
from cosim.faults.fmea import mode_of_class
from cosim.slaves.base import Causality
from cosim.slaves.parameters import Parameter
from cosim.slaves.python_slave import PythonSlave, register


@register("fault-diagnosis")
class FaultDiagnosis(PythonSlave):
    PARAMETERS = (
        Parameter("model", "path", description="the saved forest (cosim diagnose's model.joblib)"),
        Parameter("every", "real", 1.0, above=0, unit="s", description="classify this often"),
        Parameter("after", "real", 10.0, minimum=0, unit="s", description="first classification"),
        Parameter("average_of", "integer", 5, minimum=1, maximum=10 ** 6,
                  description="average the probabilities of so many classifications"),
        Parameter("min_probability", "real", 0.5, minimum=0, below=1,
                  description="undecided (class 0) below this share of the votes"),
        Parameter("settle", "real", 0.0, minimum=0, unit="s",
                  description="undecided (class 0) for this many seconds after the input `resets` changes, "
                              "the votes cleared"),
        Parameter("fault_after_reset", "boolean", False,
                  description="name a fault only once the input `resets` has changed since healthy was named"),
    )

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        p = self.parameters
        try:
            self.forest, self.definition, _ = load_model(p.model)
        except CosimError as error:
            raise self.fail("model", str(error)) from None
        self.every, self.after = p.every, p.after
        self.votes = VoteAverage(self.forest.classes_, p.average_of, p.settle)
        self.naming = Naming(p.min_probability, p.fault_after_reset)
        self._features = [self.declare(n, Causality.INPUT, description="feature of the identified model")
                          for n in self.definition.names]
        self._resets = self.declare("resets", Causality.INPUT, description="the identification's gain resets so "
                                    "far") if p.settle or p.fault_after_reset else None
        self._class = self.declare("class", Causality.OUTPUT, description="diagnosed class of Table 5")
        self._probability = self.declare("probability", Causality.OUTPUT, description="its share of the votes")
        self._next = self.after
        self._named: list[tuple[float, int]] = []  # (time, class) at every change of the diagnosed class

    def do_step(self, time: float, step: float) -> None:
        end = time + step
        if end + 1e-9 < self._next:
            return
        self._next = end + self.every
        features = self.definition.vectors(self.values[self._features])
        # a model that is not there yet (or of no gain) says nothing
        probabilities = self.forest.predict_proba(features)[0] if np.all(np.isfinite(features)) else None
        resets = 0.0 if self._resets is None else float(self.values[self._resets])
        decided, share = self.naming.name(self.votes.vote(end, probabilities, resets), resets)
        self.values[[self._class, self._probability]] = [decided, share]
        first = not self._named and probabilities is not None
        if first or (self._named and self._named[-1][1] != decided):
            self._named.append((end, decided))  # every change, from the first classification on

    def summary(self) -> str | None:
        if not self._named:
            return "no diagnosis (the identified model never had finite features)"
        since, last = self._named[-1]
        mode = mode_of_class(last) if last else None
        name = "undecided" if not last else "healthy" if mode is None else f"{mode.name} " + \
            ("fault" if last == mode.fault_class else "failed")
        history = ", ".join(f"{c} at {t:g} s" for t, c in self._named[-6:])
        return f"class {last} ({name}) since t = {since:g} s; the diagnosis named {history}" + \
            (f" (and {len(self._named) - 6} changes before)" if len(self._named) > 6 else "")
