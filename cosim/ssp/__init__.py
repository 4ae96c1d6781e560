"""SSP 1.0 (the Modelica Association's System Structure and Parameterization): a system of FMUs read from an
`.ssp` archive as a cosim Scenario (`reader`), and a scenario's FMUs written as one (`writer`).

What fmpy offers and what it lacks. `fmpy.ssp.ssd` parses an SSD after validating it against the SSP 1.0 XML
schemas it ships; cosim validates against those same schemas (`system_structure.SCHEMAS`) and parses with lxml
itself, because fmpy's reader
- reports a schema error as a line number, not as the element's path, and stops at nothing else (a connection
  to a component that does not exist, a connector kind that cannot feed another, an undefined unit);
- drops the connectors' units (its Connector keeps a name and a kind) and so cannot convert units;
- looks for a connection's LinearTransformation in the ssd namespace, where SSP 1.0 puts it in ssc (so it
  never finds one: tests/test_ssp.py shows it);
- does not read ssd:DefaultExperiment, and finds FMUs and parameter files only inside the archive;
- has no writer.
`fmpy.ssp.simulation.simulate_ssp` runs FMI 1.0/2.0 Co-Simulation FMUs only, every connection one step late,
with no unit conversion and none of the SSD's parameter bindings, and fails on an input connector that no
connection drives: cosim runs an SSP's FMUs with its own master instead.
"""
