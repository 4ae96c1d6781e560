"""An .ssp archive as a cosim Scenario: its system (cosim.ssp.system_structure) turned into a connection
file's tables and checked by the same code as a TOML scenario (cosim.scenario.build_scenario), so that the
FMUs' variables, causalities, types, bounds and algebraic loops are checked alike; an error found there is
reported at the SSD element it came from.

The run's settings: start and stop from ssd:DefaultExperiment (start 0 when absent, as in a TOML file;
--stop-time replaces the stop). SSP 1.0 has no communication step: it is read from cosim's annotation (which
`cosim export-ssp` writes) or given with --step, else the file is refused. What is recorded: the annotation's
list, else every output connector the SSD declares.
"""

from __future__ import annotations

from pathlib import Path

from cosim.errors import ScenarioError, did_you_mean, shown, shown_path
from cosim.scenario import Scenario, build_scenario
from cosim.slaves.base import Causality
from cosim.ssp.system_structure import SSD, SystemStructure, read_system_structure
from cosim.toml_reader import TomlReader, finite

_CAUSALITIES = {"input": Causality.INPUT, "output": Causality.OUTPUT, "parameter": Causality.PARAMETER}


class _SspPlaces(TomlReader):
    """The scenario checks' reader: a key of the tables built from the SSD is reported as the element that
    gave it ('connections[2].to' as '/ssd:System/ssd:Connections/ssd:Connection[3]')."""

    def __init__(self, path: Path, places: dict[str, str], system: SystemStructure):
        super().__init__(path)
        self.places = places
        self.sources = {shown_path(c.fmu, 50): c.source for c in system.components.values()}

    def error(self, key: str, problem: str) -> ScenarioError:
        for extracted, source in self.sources.items():  # an FMU by its source, not by its extracted copy's path
            problem = problem.replace(f"(FMU {extracted}", f"(FMU {source}")
        known = [k for k in self.places if key == k or key.startswith(k + ".") or key.startswith(k + " ")]
        if not known or key in self.overridden:
            return super().error(key, problem)
        return ScenarioError(shown_path(self.path, 100), self.places[max(known, key=len)], problem)


def _number(system: SystemStructure, place: str, text: str, name: str, convert: type = float):
    """An annotation's number, or an error at `place`."""
    try:
        value = convert(text)
    except ValueError:
        value = None
    if value is None or not finite(value):
        raise ScenarioError(shown_path(system.path, 100), place, f"{name} must be a finite number, not {shown(text)}")
    return value


def _tables(system: SystemStructure, stop_time: float | None, step: float | None) -> tuple[dict, dict[str, str]]:
    """The connection file's tables of the system, and the SSD place of each key."""
    experiment = system.experiment
    simulation = {"start": system.start if system.start is not None else 0.0,
                  "algorithm": experiment.get("algorithm", "gauss-seidel")}
    if system.stop is not None:
        simulation["stop"] = system.stop
    elif stop_time is None:
        raise ScenarioError(shown_path(system.path, 100), system.times_place,
                            "no stop time: ssd:DefaultExperiment has no stopTime; give --stop-time")
    if step is None and "step" not in experiment:
        raise ScenarioError(shown_path(system.path, 100), system.experiment_place,
                            "no communication step (SSP 1.0 has no place for one): give --step, or a "
                            "cosim:Experiment step in an ssc:Annotation of type 'org.cosim'")
    if "step" in experiment:
        simulation["step"] = _number(system, system.experiment_place, experiment["step"], "step")
    places = {"simulation": system.experiment_place, "simulation.start": system.times_place,
              "simulation.stop": system.times_place, "record": system.experiment_place,
              "connections": f"{SSD}: /ssd:System/ssd:Connections"}  # an algebraic loop
    slaves = {}
    for name, component in system.components.items():
        spec = {"fmu": str(component.fmu), "start": dict(component.start)}
        if component.interface:
            spec["interface"] = component.interface
        for setting, convert in (("tolerance", float), ("step_multiple", int)):
            if setting in component.settings:
                spec[setting] = _number(system, component.place, component.settings[setting], setting, convert)
        if "isolate" in component.settings:
            spec["isolate"] = component.settings["isolate"] == "true"
        slaves[name] = spec
        places[f"slaves.{name}"] = component.place
        places.update({f"slaves.{name}.start.{v}": where for v, where in component.start_places.items()})
    connections = []
    for i, link in enumerate(system.links):
        connections.append({"from": ".".join(link.source), "to": ".".join(link.target), "factor": link.factor,
                            "offset": link.offset})
        places[f"connections[{i}]"] = link.place
    if "record" in experiment:
        interval = _number(system, system.experiment_place, experiment.get("interval", str(step or simulation["step"])),
                           "interval")
        record = {"variables": experiment["record"], "interval": interval,
                  "file": experiment.get("file", f"{system.path.stem}.csv")}
    else:
        outputs = [(f"{n}.{c.name}", c.place) for n, component in system.components.items()
                   for c in component.connectors.values() if c.kind == "output"]
        record = {"variables": [column for column, _ in outputs]} if outputs else {}
        places.update({f"record.variables[{i}]": place for i, (_, place) in enumerate(outputs)})
    data = {"description": system.description, "simulation": simulation, "slaves": slaves,
            "connections": connections, "record": record}
    return data, places


def _check_connectors(system: SystemStructure, scenario: Scenario) -> None:
    """A declared connector names a variable of the FMU, of the causality its kind says (SSP: they must match)."""
    for name, component in system.components.items():
        variables = scenario.slaves[name].variables
        for connector in component.connectors.values():
            info = variables.get(connector.name)
            if info is None:
                raise ScenarioError(shown_path(system.path, 100), connector.place,
                                    f"connector '{connector.name}' is no variable of {component.source}"
                                    f"{did_you_mean(connector.name, variables)}")
            wanted = _CAUSALITIES.get(connector.kind)
            if wanted is not None and info.causality is not wanted:
                raise ScenarioError(shown_path(system.path, 100), connector.place,
                                    f"connector '{connector.name}' is declared {connector.kind} but the FMU's "
                                    f"variable is {info.causality.value}")


def load_ssp(path: Path, stop_time: float | None = None, sets: list[str] | None = None,
             fmus: list[str] | None = None, step: float | None = None) -> Scenario:
    """The Scenario of the .ssp at `path`, with the CLI's overrides (--stop-time, --set, --fmu, --step)."""
    system = read_system_structure(path)
    data, places = _tables(system, stop_time, step)
    reader = _SspPlaces(path, places, system)
    scenario = build_scenario(reader, system.text, data, stop_time, sets, fmus, step)
    _check_connectors(system, scenario)
    return scenario
