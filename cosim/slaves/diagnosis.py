"""Online fault diagnosis as a slave: the trained random forest applied to the identified model.

Inputs: the features of the model's definition (e.g. `a1`, ..., `b4`, `gain`), connected from an
arx-identification slave of the same orders and settings as the training data's. Outputs: `class` (the
class of Table 5 the forest finds most probable, or 0, undecided: before the first diagnosis, and while no
class reaches `min_probability`) and `probability` (the forest's share of votes for the most probable
class). It classifies every `every` seconds from `after` on (an identification needs time to converge),
averaging the probabilities of the last `average_of` classifications, which damps the noise of a model
identified online. After a fault the identified model is for a while a blend of the plant before and
after, which no class describes; the threshold keeps such blends from being reported as a third class.
"""

from __future__ import annotations

import numpy as np

from cosim.diagnosis.model_file import load_model
from cosim.errors import CosimError
from cosim.slaves.base import Causality
from cosim.slaves.python_slave import PythonSlave, register


@register("fault-diagnosis")
class FaultDiagnosis(PythonSlave):
    PATH_PARAMETERS = ("model",)

    def __init__(self, name: str, model: str, every: float = 1.0, after: float = 10.0, average_of: int = 5,
                 min_probability: float = 0.5):
        super().__init__(name)
        if not float(every) > 0 or float(after) < 0 or int(average_of) < 1 or not 0 <= min_probability < 1:
            raise CosimError(f"slave '{name}': every must be positive, after at least 0, average_of at least 1, "
                             f"min_probability in [0, 1)")
        self.min_probability = float(min_probability)
        self.forest, self.definition, _ = load_model(model)
        self.every, self.after, self.average_of = float(every), float(after), int(average_of)
        self._features = [self.declare(n, Causality.INPUT, description="feature of the identified model")
                          for n in self.definition.names]
        self._class = self.declare("class", Causality.OUTPUT, description="diagnosed class of Table 5")
        self._probability = self.declare("probability", Causality.OUTPUT, description="its share of the votes")
        self._recent: list[np.ndarray] = []
        self._next = self.after

    def do_step(self, time: float, step: float) -> None:
        end = time + step
        if end + 1e-9 < self._next:
            return
        self._next = end + self.every
        features = self.values[self._features]
        if not np.all(np.isfinite(features)):
            return  # a model that is not there yet says nothing
        probabilities = self.forest.predict_proba(features.reshape(1, -1))[0]
        self._recent = (self._recent + [probabilities])[-self.average_of:]
        mean = np.mean(self._recent, axis=0)
        best = int(np.argmax(mean))
        decided = self.forest.classes_[best] if mean[best] >= self.min_probability else 0
        self.values[[self._class, self._probability]] = [decided, mean[best]]
