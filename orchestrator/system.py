"""System descriptions in SSP 1.0 (``.ssd``): units, their FMU files, connections, parameters.

Only what a co-simulation of FMUs needs is read: ``ssd:Component`` elements (name,
``source`` relative to the ``.ssd`` file), their ``ssd:Connectors``, the
``ssd:Connections`` between them, and parameter values bound to components through
``ssd:ParameterBindings`` holding an inline ``ssv:ParameterSet``. The same files load in
OSP libcosim (``CosimExecution.from_ssp_file``).

Reference: Modelica Association, System Structure and Parameterization 1.0 (2019).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from floatover_fmu.errors import FloatoverError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


class SystemError_(FloatoverError, ValueError):
    """A system description is malformed or inconsistent."""


@dataclass
class Component:
    name: str
    source: Path
    parameters: dict = field(default_factory=dict)
    connectors: dict = field(default_factory=dict)  # name -> kind


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass
class System:
    name: str
    components: dict
    connections: list
    path: Path | None = None
    default_step: float | None = None


def _q(tag):
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


def read_ssd(path) -> System:
    """Parse a ``.ssd`` file; SystemError_ names the file and what is wrong."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SystemError_(f"{path}: cannot be read as SSP ({exc})") from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise SystemError_(f"{path}: no ssd:System element")
    components = {}
    for comp in system.iterfind("ssd:Elements/ssd:Component", NS):
        name, source = comp.get("name"), comp.get("source")
        if not name or not source:
            raise SystemError_(f"{path}: a ssd:Component lacks 'name' or 'source'")
        connectors = {
            c.get("name"): c.get("kind") for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS)
        }
        params = {}
        for p in comp.iterfind(".//ssv:Parameter", NS):
            value = next(iter(p), None)
            if value is None:
                continue
            tag = value.tag.split("}")[1]
            raw = value.get("value")
            params[p.get("name")] = float(raw) if tag in ("Real", "Integer") else raw
        components[name] = Component(name, (path.parent / source).resolve(), params, connectors)
    connections = []
    for c in system.iterfind("ssd:Connections/ssd:Connection", NS):
        conn = Connection(
            c.get("startElement"),
            c.get("startConnector"),
            c.get("endElement"),
            c.get("endConnector"),
        )
        for element, connector in (
            (conn.start_element, conn.start_connector),
            (conn.end_element, conn.end_connector),
        ):
            if element not in components:
                raise SystemError_(f"{path}: connection names unknown component {element!r}")
            if components[element].connectors and connector not in components[element].connectors:
                raise SystemError_(f"{path}: component {element!r} has no connector {connector!r}")
        connections.append(conn)
    step = None
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        for ann in experiment.iter():
            if ann.get("stepSize"):
                step = float(ann.get("stepSize"))
    return System(system.get("name", path.stem), components, connections, path, step)


def write_ssd(path, name, components, connections, *, stop_time=None):
    """Write a ``.ssd`` file.

    Parameters
    ----------
    components : list of (name, source, connectors, parameters)
        ``connectors`` is a list of (connector name, kind) with kind ``input``,
        ``output`` or ``parameter``; ``parameters`` a dict of name -> float or str.
    connections : list of (start element, start connector, end element, end connector)
    """
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": name})
    system = ET.SubElement(root, _q("ssd:System"), {"name": name})
    elements = ET.SubElement(system, _q("ssd:Elements"))
    for comp_name, source, connectors, params in components:
        comp = ET.SubElement(
            elements,
            _q("ssd:Component"),
            {"name": comp_name, "source": source, "type": "application/x-fmu-sharedlibrary"},
        )
        conns = ET.SubElement(comp, _q("ssd:Connectors"))
        for cname, kind in connectors:
            c = ET.SubElement(conns, _q("ssd:Connector"), {"name": cname, "kind": kind})
            ET.SubElement(c, _q("ssc:Real"))
        if params:
            bindings = ET.SubElement(comp, _q("ssd:ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd:ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd:ParameterValues"))
            pset = ET.SubElement(
                values,
                _q("ssv:ParameterSet"),
                {"version": "1.0", "name": f"{comp_name}_parameters"},
            )
            plist = ET.SubElement(pset, _q("ssv:Parameters"))
            for pname, value in params.items():
                p = ET.SubElement(plist, _q("ssv:Parameter"), {"name": pname})
                if isinstance(value, str):
                    ET.SubElement(p, _q("ssv:String"), {"value": value})
                else:
                    ET.SubElement(p, _q("ssv:Real"), {"value": repr(float(value))})
    conn_el = ET.SubElement(system, _q("ssd:Connections"))
    for a, b, c, d in connections:
        ET.SubElement(
            conn_el,
            _q("ssd:Connection"),
            {"startElement": a, "startConnector": b, "endElement": c, "endConnector": d},
        )
    if stop_time is not None:
        ET.SubElement(
            root,
            _q("ssd:DefaultExperiment"),
            {"startTime": "0.0", "stopTime": repr(float(stop_time))},
        )
    tree = ET.ElementTree(root)
    ET.indent(tree)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return Path(path)
