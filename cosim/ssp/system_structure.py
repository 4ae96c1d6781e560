"""An .ssp archive's SystemStructure.ssd (and its .ssv parameter sets) read into plain records and checked:
first against the SSP 1.0 XML schemas (the copies fmpy ships), then for what a schema cannot say: references
that resolve (components, connectors, units, FMU and .ssv files), connector kinds that fit (an output or a
parameter feeds an input or a parameter) and units that convert. Every error names the archive, the file in
it and the element's path, as the TOML errors name the key:

    system.ssp: SystemStructure.ssd: /ssd:System/ssd:Connections/ssd:Connection[3]: endElement 'plnt' is not a
    component (did you mean 'plant'?)

cosim runs one flat system of FMU components: nested systems, signal dictionaries, connections to the
system's own connectors and parameter mappings (.ssm) are reported as not supported. An FMU or .ssv source
is taken from the archive, or else read as a path relative to the folder that holds the .ssp. What SSP 1.0
has no place for (the communication step, the master algorithm, what to record, an FMU's solver tolerance)
is kept in annotations of type ANNOTATION, which other tools skip.
"""

from __future__ import annotations

import functools
import posixpath
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

import fmpy.ssp.ssd
from lxml import etree

from cosim import scratch
from cosim.errors import CosimError, ScenarioError, did_you_mean, shown, shown_path
from cosim.ssp.units import BASE_UNITS, Unit, conversion
from cosim.toml_reader import MAX_FILE_BYTES, regular_file

NS = dict(fmpy.ssp.ssd.ns)  # ssc, ssd, ssm, ssv, ssb: the SSP 1.0 namespaces
ANNOTATION = "org.cosim"  # the type of cosim's annotations
NS["cosim"] = "urn:cosim:ssp"  # the namespace of their elements
SCHEMAS = Path(fmpy.ssp.ssd.__file__).parent / "schema"
SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SOURCE_KINDS = ("output", "parameter", "calculatedParameter")  # what may start a connection
TARGET_KINDS = ("input", "parameter")  # what a connection may drive
IMPLEMENTATIONS = {"any": None, "CoSimulation": "CoSimulation", "ModelExchange": "ModelExchange"}
_PREFIXES = {uri: prefix for prefix, uri in NS.items()}


@dataclass
class Connector:
    name: str
    kind: str
    unit: Unit | None
    place: str


@dataclass
class Component:
    """An FMU component: where its FMU is, its connectors, and its start values with where each was given."""

    name: str
    source: str
    fmu: Path
    interface: str | None
    connectors: dict[str, Connector]
    start: dict[str, object] = field(default_factory=dict)
    start_places: dict[str, str] = field(default_factory=dict)
    settings: dict[str, str] = field(default_factory=dict)  # cosim's annotation: tolerance, step_multiple, isolate
    place: str = ""


@dataclass
class Link:
    """A connection: target = factor * source + offset, the unit conversion and the linear transformation
    composed."""

    source: tuple[str, str]
    target: tuple[str, str]
    factor: float
    offset: float
    place: str


@dataclass
class SystemStructure:
    path: Path
    text: str
    name: str
    description: str
    components: dict[str, Component]
    links: list[Link]
    units: dict[str, Unit]
    start: float | None
    stop: float | None
    experiment: dict[str, object]  # cosim's annotation: step, algorithm, interval, file (text), record (a list)
    times_place: str  # where the start and stop are (ssd:DefaultExperiment), or would be
    experiment_place: str  # where cosim's annotation is, or else times_place


@functools.cache
def _schema(name: str) -> etree.XMLSchema:
    """One of SSP 1.0's schemas, compiled once."""
    return etree.XMLSchema(file=str(SCHEMAS / name))


class _Archive:
    """The open archive and the errors that name it."""

    def __init__(self, path: Path, archive: zipfile.ZipFile):
        self.path, self.zip = path, archive
        self.members = set(archive.namelist())
        self._folder: Path | None = None

    def error(self, place: str, problem: str) -> ScenarioError:
        return ScenarioError(shown_path(self.path, 100), place, problem)

    def xml(self, member: str, schema: str) -> etree._Element:
        """A member parsed and valid by `schema`; an error at the first element the schema rejects."""
        info = self.zip.getinfo(member)
        if info.file_size > MAX_FILE_BYTES:
            raise self.error(member, f"is larger than {MAX_FILE_BYTES // 2 ** 20} MiB")
        parser = etree.XMLParser(resolve_entities=False, no_network=True)
        try:
            root = etree.fromstring(self.zip.read(member), parser)
        except etree.XMLSyntaxError as error:
            raise self.error(member, f"not well-formed XML: {shown(str(error), 120, quote=False)}") from None
        validator = _schema(schema)
        if not validator.validate(root):
            entry = validator.error_log[0]
            try:
                found = root.getroottree().xpath(entry.path, namespaces={k: v for k, v in root.nsmap.items() if k})
            except etree.XPathError:  # a prefix declared below the root: the path as libxml2 gives it
                found = []
            where = element_path(found[0]) if found and isinstance(found[0], etree._Element) else entry.path
            raise self.error(f"{member}: {where}", f"does not conform to SSP 1.0: {_prefixed(entry.message)}")
        return root

    def file(self, source: str, place: str, what: str) -> tuple[str | None, Path]:
        """A source URI: (the archive member, its extracted copy) when the archive holds it, else (None, the
        path relative to the .ssp's folder)."""
        uri = urlparse(source)
        if uri.scheme not in ("", "file") or uri.netloc:
            raise self.error(place, f"source {shown(source)}: only relative paths and file: URIs are supported")
        member = posixpath.normpath(unquote(uri.path)).lstrip("/") if not uri.scheme else None
        if member in self.members:
            if self._folder is None:
                self._folder = scratch.folder("ssp-")
            return member, Path(self.zip.extract(member, self._folder))
        path = Path(unquote(uri.path))
        path = path if path.is_absolute() else self.path.resolve().parent / path
        try:
            regular_file(path, what)
        except CosimError:
            raise self.error(place, f"source {shown(source)} is neither in the archive nor a file at "
                                    f"{shown_path(path)}") from None
        return None, path


def _prefixed(message: str) -> str:
    """A schema message with '{namespace}Name' written 'prefix:Name' (other braces, a set of values, kept)."""
    text = re.sub(r"\{([^}]*)\}", lambda m: f"{_PREFIXES[m.group(1)]}:" if m.group(1) in _PREFIXES else m.group(0),
                  message)
    return text.rstrip(".")


def element_path(element: etree._Element) -> str:
    """The element's XPath below the document's root, with the SSP prefixes and an index among same-named
    siblings where there are several: /ssd:System/ssd:Connections/ssd:Connection[3]."""
    steps = []
    while element.getparent() is not None:
        qname = etree.QName(element)
        same = [e for e in element.getparent() if e.tag == element.tag]
        index = f"[{same.index(element) + 1}]" if len(same) > 1 else ""
        steps.append(f"{_PREFIXES.get(qname.namespace, '')}:{qname.localname}{index}")
        element = element.getparent()
    return "/" + "/".join(reversed(steps))


def _place(member: str, element: etree._Element) -> str:
    return f"{member}: {element_path(element)}"


def _annotation(element: etree._Element, tag: str) -> tuple[dict[str, str], etree._Element | None]:
    """The attributes of cosim's annotation element `tag` under `element`, and the element."""
    found = element.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/cosim:{tag}", NS)
    return (dict(found.attrib), found) if found is not None else ({}, None)


def _units(archive: _Archive, member: str, elements: list[etree._Element], known: dict[str, Unit]) -> dict[str, Unit]:
    """`known` and the units defined by `elements` (ssc:Unit)."""
    units = dict(known)
    for element in elements:
        base = element.find("ssc:BaseUnit", NS)
        name = element.get("name")
        if name in units and units[name] is not known.get(name):
            raise archive.error(_place(member, element), f"unit '{name}' is defined twice")
        units[name] = Unit(name, tuple(int(base.get(b, 0)) for b in BASE_UNITS), float(base.get("factor", 1.0)),
                           float(base.get("offset", 0.0)))
    return units


def _unit(archive: _Archive, place: str, name: str | None, units: dict[str, Unit]) -> Unit | None:
    if name is None:
        return None
    if name not in units:
        raise archive.error(place, f"unit '{shown(name, 40, quote=False)}' is not defined in ssd:Units"
                                   f"{did_you_mean(name, units)}")
    return units[name]


def _connectors(archive: _Archive, element: etree._Element, units: dict[str, Unit]) -> dict[str, Connector]:
    connectors = {}
    for c in element.findall("ssd:Connectors/ssd:Connector", NS):
        place, name = _place(SSD, c), c.get("name")
        if name in connectors:
            raise archive.error(place, f"connector '{name}' is declared twice")
        real = c.find("ssc:Real", NS)
        connectors[name] = Connector(name, c.get("kind"), _unit(archive, place, None if real is None else
                                                                 real.get("unit"), units), place)
    return connectors


_VALUE_TYPES = {"Real": float, "Integer": int, "Boolean": lambda text: text.strip() in ("true", "1"),
                "String": str, "Binary": str}


def _parameter_set(archive: _Archive, member: str, parameter_set: etree._Element, units: dict[str, Unit],
                   prefix: str):
    """(name without the prefix, value, unit, place) of each parameter whose name starts with `prefix`."""
    units = _units(archive, member, parameter_set.findall("ssv:Units/ssc:Unit", NS), units)
    for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", NS):
        name, place = p.get("name"), _place(member, p)
        if not name.startswith(prefix):
            continue  # SSP: a binding's parameters without its prefix are not for it
        value = next(c for c in p if etree.QName(c).localname != "Annotations")  # the schema asks for one
        kind = etree.QName(value).localname
        if kind not in _VALUE_TYPES:
            raise archive.error(place, f"{kind} parameters are not supported (Real, Integer, Boolean, String and "
                                       f"Binary are)")
        unit = _unit(archive, place, value.get("unit"), units)
        yield name[len(prefix):], _VALUE_TYPES[kind](value.get("value")), unit, place


def _bindings(archive: _Archive, element: etree._Element, units: dict[str, Unit]):
    """Every parameter of an element's bindings: (name, value, unit, place)."""
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        place = _place(SSD, binding)
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise archive.error(place, "parameter mappings (ssd:ParameterMapping, .ssm) are not supported")
        if binding.get("type", "application/x-ssp-parameter-set") != "application/x-ssp-parameter-set":
            raise archive.error(place, f"binding type '{binding.get('type')}' is not supported "
                                       f"(application/x-ssp-parameter-set is)")
        prefix = binding.get("prefix", "")
        if binding.get("source") is not None:
            member, _ = archive.file(binding.get("source"), place, "parameter set")
            if member is None:
                raise archive.error(place, f"source '{binding.get('source')}': a parameter set must be in the "
                                           f"archive")
            yield from _parameter_set(archive, member, archive.xml(member, "SystemStructureParameterValues.xsd"),
                                      units, prefix)
        for inline in binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
            yield from _parameter_set(archive, SSD, inline, units, prefix)


def _set_start(archive: _Archive, component: Component, name: str, value, unit: Unit | None, place: str) -> None:
    connector = component.connectors.get(name)
    if unit is not None and connector is not None and connector.unit is not None and unit != connector.unit:
        try:
            factor, offset = conversion(unit, connector.unit)
        except CosimError as error:
            raise archive.error(place, f"{error} (the connector '{name}' is in '{connector.unit.name}')") from None
        value = factor * value + offset
    component.start[name], component.start_places[name] = value, place


def _component(archive: _Archive, element: etree._Element, units: dict[str, Unit]) -> Component:
    place, name = _place(SSD, element), element.get("name")
    if element.get("type", FMU_TYPE) != FMU_TYPE:
        raise archive.error(place, f"component type '{element.get('type')}' is not supported (FMUs are: {FMU_TYPE})")
    implementation = element.get("implementation", "any")
    if implementation not in IMPLEMENTATIONS:
        raise archive.error(place, f"implementation '{implementation}' is not supported (any, CoSimulation or "
                                   f"ModelExchange are)")
    if "." in name:
        raise archive.error(place, f"component name '{name}' must not contain '.' (cosim names variables "
                                   f"'component.variable')")
    _, fmu = archive.file(element.get("source"), place, "FMU")
    settings, _ = _annotation(element, "Slave")
    component = Component(name, element.get("source"), fmu, IMPLEMENTATIONS[implementation],
                          _connectors(archive, element, units), settings=settings, place=place)
    for variable, value, unit, where in _bindings(archive, element, units):
        _set_start(archive, component, variable, value, unit, where)
    return component


def _link(archive: _Archive, element: etree._Element, components: dict[str, Component]) -> Link:
    place = _place(SSD, element)
    ends = []
    for end, kinds, role in (("start", SOURCE_KINDS, "an output or a parameter"),
                             ("end", TARGET_KINDS, "an input or a parameter")):
        component, connector = element.get(f"{end}Element"), element.get(f"{end}Connector")
        if component is None:
            raise archive.error(place, f"{end}Connector '{connector}' is a connector of the system: connections to "
                                       f"the system's own connectors are not supported")
        if component not in components:
            raise archive.error(place, f"{end}Element '{shown(component, 40, quote=False)}' is not a component"
                                       f"{did_you_mean(component, components)}")
        declared = components[component].connectors
        if connector not in declared:
            raise archive.error(place, f"{end}Connector '{shown(connector, 40, quote=False)}' is not a connector "
                                       f"of '{component}'{did_you_mean(connector, declared)}")
        if declared[connector].kind not in kinds:
            raise archive.error(place, f"{end}Connector '{component}.{connector}' is {declared[connector].kind}; "
                                       f"a connection {'starts at' if end == 'start' else 'ends at'} {role}")
        ends.append(declared[connector])
    factor, offset = 1.0, 0.0
    source, target = ends
    if element.get("suppressUnitConversion", "false") not in ("true", "1") and source.unit and target.unit:
        try:
            factor, offset = conversion(source.unit, target.unit)
        except CosimError as error:
            raise archive.error(place, str(error)) from None
    for transformation in element.findall("ssc:*", NS):
        kind = etree.QName(transformation).localname
        if kind != "LinearTransformation":
            raise archive.error(_place(SSD, transformation), f"{kind} is not supported (LinearTransformation is)")
        scale, shift = float(transformation.get("factor", 1.0)), float(transformation.get("offset", 0.0))
        factor, offset = scale * factor, scale * offset + shift  # SSP: units first, then the transformation
    return Link((element.get("startElement"), source.name), (element.get("endElement"), target.name), factor,
                offset, place)


def _system(archive: _Archive, text: str, root: etree._Element) -> SystemStructure:
    system = root.find("ssd:System", NS)
    for unsupported in ("ssd:Elements/ssd:System", "ssd:Elements/ssd:SignalDictionaryReference"):
        for element in system.findall(unsupported, NS):
            raise archive.error(_place(SSD, element), f"{etree.QName(element).localname} elements are not "
                                                      f"supported (cosim runs one flat system of FMU components)")
    units = _units(archive, SSD, root.findall("ssd:Units/ssc:Unit", NS), {})
    components: dict[str, Component] = {}
    for element in system.findall("ssd:Elements/ssd:Component", NS):
        if element.get("name") in components:
            raise archive.error(_place(SSD, element), f"a second component named '{element.get('name')}'")
        component = _component(archive, element, units)
        components[component.name] = component
    if not components:
        raise archive.error(f"{SSD}: {element_path(system)}", "holds no component (ssd:Elements/ssd:Component)")
    for variable, value, unit, place in _bindings(archive, system, units):
        name, _, variable = variable.partition(".")
        if name not in components or not variable:
            raise archive.error(place, f"a parameter of the system must be named 'component.variable'; "
                                       f"'{shown(name, 40, quote=False)}' is not a component"
                                       f"{did_you_mean(name, components)}")
        _set_start(archive, components[name], variable, value, unit, place)
    links = [_link(archive, e, components) for e in system.findall("ssd:Connections/ssd:Connection", NS)]
    default = root.find("ssd:DefaultExperiment", NS)
    times = [None if default is None or default.get(t) is None else float(default.get(t))
             for t in ("startTime", "stopTime")]
    experiment, annotation = _annotation(default, "Experiment") if default is not None else ({}, None)
    if annotation is not None and annotation.find("cosim:Record", NS) is not None:
        experiment["record"] = [r.get("variable") for r in annotation.findall("cosim:Record", NS)]
    times_place = _place(SSD, default) if default is not None else SSD
    description = system.get("description") or root.get("description") or ""
    return SystemStructure(archive.path, text, root.get("name"), description, components, links, units, *times,
                           experiment, times_place, _place(SSD, annotation) if annotation is not None else times_place)


def read_system_structure(path: Path) -> SystemStructure:
    """The checked system of the .ssp at `path`; a ScenarioError naming the element when it is not valid."""
    regular_file(path, "SSP archive")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as error:
        raise ScenarioError(shown_path(path, 100), "", f"not a zip archive (an .ssp is a zip holding {SSD}): "
                                                       f"{shown(str(error), 80, quote=False)}") from None
    with archive:
        reader = _Archive(path, archive)
        if SSD not in reader.members:
            raise reader.error("", f"holds no {SSD} at its root{did_you_mean(SSD, reader.members)}")
        root = reader.xml(SSD, "SystemStructureDescription.xsd")
        text = archive.read(SSD).decode("utf-8", errors="replace")
        return _system(reader, text, root)
