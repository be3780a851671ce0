"""System descriptions in SSP 1.0 (``.ssd``): units, their FMU files, connections, parameters.

Only what a co-simulation of FMUs needs is read: ``ssd:Component`` elements (name,
``source`` relative to the ``.ssd`` file), their ``ssd:Connectors``, the
``ssd:Connections`` between them, and parameter values bound to components through
``ssd:ParameterBindings`` holding an inline ``ssv:ParameterSet``. The same files load in
OSP libcosim (``CosimExecution.from_ssp_file``).

Reference: Modelica Association, System Structure and Parameterization 1.0 (2019).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from floatover_fmu.errors import FloatoverError
from floatover_fmu.files import atomic_write

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


class SystemFileError(FloatoverError, ValueError):
    """A system description is malformed or inconsistent."""


@dataclass
class Component:
    name: str
    source: Path
    parameters: dict = field(default_factory=dict)
    connectors: dict = field(default_factory=dict)  # name -> kind
    raw_source: str | None = None  # as the system file writes it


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


ARCHIVE_SSD = "SystemStructure.ssd"


def read_system(path, *, fmus=None) -> System:
    """A system from a ``.ssd`` file or an ``.ssp`` archive (extracted to a temporary
    folder that lives as long as the returned System).

    ``fmus`` is a folder of floatover's own FMUs: a component whose source is missing
    and is named like one of them (``Barge.fmu``, ...) is taken from there, so the
    shipped ``.ssd`` files run without a build step of their own. A source missing
    otherwise is an error naming the component and the file."""
    path = Path(path)
    archive = path.suffix.lower() == ".ssp"
    if archive:
        if not path.exists():
            raise SystemFileError(f"{path}: no such file (expected a .ssd or .ssp system)")
        if not path.is_file():
            raise SystemFileError(f"{path}: is not a regular file (expected an SSP archive)")
        system = _read_archive(path)
    else:
        system = read_ssd(path)
    for comp in system.components.values():
        if comp.source.exists():
            if not comp.source.is_file():
                raise SystemFileError(
                    f"{path}: component {comp.name!r}: {comp.source} is not a regular file "
                    "(expected an FMU)"
                )
            continue
        # an archive brings its own units: a missing one is not replaced by floatover's
        if not archive and fmus is not None and (Path(fmus()) / comp.source.name).exists():
            comp.source = Path(fmus()) / comp.source.name
            continue
        raise SystemFileError(
            f"{path}: component {comp.name!r}: FMU file {comp.source} does not exist"
        )
    return system


#: the most an SSP archive may extract to [bytes], and the largest ratio of a member's size
#: to its compressed size (an FMU deflates by 2 to 10; a zip bomb by a thousand)
MAX_ARCHIVE_BYTES = 2**30
MAX_COMPRESSION_RATIO = 200


def _check_members(path: Path, z: zipfile.ZipFile, tmp: str):
    total = 0
    for info in z.infolist():
        target = (Path(tmp) / info.filename).resolve()
        if not target.is_relative_to(Path(tmp).resolve()):
            raise SystemFileError(f"{path}: entry {info.filename!r} points outside the archive")
        total += info.file_size
        if info.file_size > MAX_COMPRESSION_RATIO * max(info.compress_size, 1) + 2**20:
            raise SystemFileError(
                f"{path}: entry {info.filename!r} expands {info.file_size} bytes from "
                f"{info.compress_size}: more than {MAX_COMPRESSION_RATIO} times (not an SSP "
                "archive's FMU)"
            )
    if total > MAX_ARCHIVE_BYTES:
        raise SystemFileError(
            f"{path}: extracts to {total} bytes, more than the {MAX_ARCHIVE_BYTES} accepted"
        )


def _read_archive(path: Path) -> System:
    tmp = tempfile.mkdtemp(prefix="floatover_ssp_")
    try:
        with zipfile.ZipFile(path) as z:
            _check_members(path, z, tmp)
            z.extractall(tmp)
    except (OSError, zipfile.BadZipFile) as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise SystemFileError(f"{path}: cannot be read as an SSP archive ({exc})") from None
    except BaseException:  # SystemFileError, or Ctrl-C during the extraction: leave nothing
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    ssd = Path(tmp) / ARCHIVE_SSD
    if not ssd.exists():
        shutil.rmtree(tmp, ignore_errors=True)
        raise SystemFileError(f"{path}: an SSP archive holds {ARCHIVE_SSD}; this one does not")
    try:
        system = read_ssd(ssd)
        for comp in system.components.values():  # the units are files inside the archive
            if comp.raw_source and (
                "://" in comp.raw_source or Path(comp.raw_source).is_absolute()
            ):
                raise SystemFileError(
                    f"{path}: component {comp.name!r}: source {comp.raw_source!r} is not a "
                    "file inside the archive"
                )
            if not comp.source.is_relative_to(Path(tmp).resolve()):
                raise SystemFileError(
                    f"{path}: component {comp.name!r}: source {comp.raw_source!r} points "
                    "outside the archive"
                )
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    system.path = path
    weakref.finalize(system, shutil.rmtree, tmp, True)
    return system


#: the name of every component's parameter set: hosts that apply one named set (ecos applies
#: the set named in its ``init()``, "initial" by default) apply every component's
PARAMETER_SET = "initial"
#: the time stamp of every member of an exported archive (the zip format's earliest), so
#: that an archive of the same files is the same bytes whenever it is written
ARCHIVE_TIME = (1980, 1, 1, 0, 0, 0)


def _write_member(z, arcname, data: bytes):
    info = zipfile.ZipInfo(arcname, date_time=ARCHIVE_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    z.writestr(info, data)


def export_ssp(ssd, out, *, fmus=None) -> Path:
    """Write an SSP archive of a system: ``SystemStructure.ssd`` with every component's
    source rewritten to ``resources/<file>.fmu``, and those FMUs, each member with the
    fixed time stamp :data:`ARCHIVE_TIME`. Written atomically."""
    system = read_system(ssd, fmus=fmus)
    root = ET.parse(ssd).getroot()
    sources = {}
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        source = system.components[comp.get("name")].source
        arcname = f"resources/{source.name}"
        if sources.setdefault(arcname, source) != source:
            raise SystemFileError(f"{ssd}: two components' FMUs are both named {source.name}")
        comp.set("source", arcname)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tree = ET.ElementTree(root)
    ET.indent(tree)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            _write_member(z, ARCHIVE_SSD, ET.tostring(root, encoding="utf-8", xml_declaration=True))
            for arcname, source in sorted(sources.items()):
                _write_member(z, arcname, Path(source).read_bytes())
        tmp.replace(out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise SystemFileError(f"{out}: cannot be written ({exc.strerror})") from None
    return out


def _parameter(path, component, name, element):
    """The value of an ``ssv:Parameter``'s typed child; SystemFileError for a bad one."""
    tag, raw = element.tag.split("}")[-1], element.get("value")
    try:
        if tag == "Real":
            return float(raw)
        if tag == "Integer":
            return int(raw)
        if tag == "Enumeration":  # an item's name (SSP), or its value
            try:
                return int(raw)
            except ValueError:
                if raw.strip():
                    return raw.strip()
                raise
        if tag == "Boolean":
            return {"true": True, "false": False, "1": True, "0": False}[raw.strip()]
        if tag == "String":
            return raw if raw is not None else ""
    except (TypeError, ValueError, KeyError, AttributeError):
        pass
    else:
        raise SystemFileError(
            f"{path}: component {component!r} parameter {name!r}: type {tag} is not supported"
        )
    raise SystemFileError(
        f"{path}: component {component!r} parameter {name!r}: value={raw!r} is not a {tag}"
    )


def read_ssd(path) -> System:
    """Parse a ``.ssd`` file; SystemFileError names the file and what is wrong."""
    path = Path(path)
    if path.is_dir():
        raise SystemFileError(f"{path}: is a folder; expected a .ssd file")
    if not path.exists():
        raise SystemFileError(f"{path}: no such file (expected a .ssd or .ssp system)")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SystemFileError(f"{path}: cannot be read as SSP ({exc})") from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise SystemFileError(f"{path}: no ssd:System element")
    components = {}
    for comp in system.iterfind("ssd:Elements/ssd:Component", NS):
        name, source = comp.get("name"), comp.get("source")
        if not name or not source:
            raise SystemFileError(f"{path}: a ssd:Component lacks 'name' or 'source'")
        connectors = {
            c.get("name"): c.get("kind") for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS)
        }
        params = {}
        for p in comp.iterfind(".//ssv:Parameter", NS):
            value = next(iter(p), None)
            if value is None:
                continue
            params[p.get("name")] = _parameter(path, name, p.get("name"), value)
        components[name] = Component(
            name, (path.parent / source).resolve(), params, connectors, source
        )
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
                raise SystemFileError(f"{path}: connection names unknown component {element!r}")
            if components[element].connectors and connector not in components[element].connectors:
                raise SystemFileError(
                    f"{path}: component {element!r} has no connector {connector!r}"
                )
        connections.append(conn)
    step = None
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        for ann in experiment.iter():
            if ann.get("stepSize"):
                step = _positive_number(path, "stepSize", ann.get("stepSize"))
    return System(system.get("name", path.stem), components, connections, path, step)


def _positive_number(path, attribute, raw) -> float:
    """A finite number > 0 from an attribute of a system file; SystemFileError otherwise."""
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0 or value > 1e9:
        raise SystemFileError(
            f"{path}: {attribute}={raw!r}: expected a number > 0 [s], at most 1e9 s"
        )
    return value


def write_ssd(path, name, components, connections, *, stop_time=None):
    """Write a ``.ssd`` file.

    Parameters
    ----------
    components : list of (name, source, connectors, parameters)
        ``connectors`` is a list of (connector name, kind[, type[, unit]]) with kind
        ``input``, ``output`` or ``parameter``, type ``Real`` (default), ``Integer``,
        ``Boolean`` or ``String`` and a unit of :data:`floatover_fmu.si_units.UNITS`;
        ``parameters`` a dict of name -> float, int, bool or str.
    connections : list of (start element, start connector, end element, end connector)
    """
    from floatover_fmu.si_units import UNITS

    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": name})
    system = ET.SubElement(root, _q("ssd:System"), {"name": name})
    units = set()
    elements = ET.SubElement(system, _q("ssd:Elements"))
    for comp_name, source, connectors, params in components:
        comp = ET.SubElement(
            elements,
            _q("ssd:Component"),
            {"name": comp_name, "source": source, "type": "application/x-fmu-sharedlibrary"},
        )
        conns = ET.SubElement(comp, _q("ssd:Connectors"))
        for cname, kind, *typed in connectors:
            kind_of = typed[0] if typed else "Real"
            unit = typed[1] if len(typed) > 1 else None
            c = ET.SubElement(conns, _q("ssd:Connector"), {"name": cname, "kind": kind})
            ET.SubElement(c, _q(f"ssc:{kind_of}"), {"unit": unit} if unit else {})
            if unit:
                units.add(unit)
        if params:
            bindings = ET.SubElement(comp, _q("ssd:ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd:ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd:ParameterValues"))
            pset = ET.SubElement(
                values,
                _q("ssv:ParameterSet"),
                {"version": "1.0", "name": PARAMETER_SET},
            )
            plist = ET.SubElement(pset, _q("ssv:Parameters"))
            for pname, value in params.items():
                p = ET.SubElement(plist, _q("ssv:Parameter"), {"name": pname})
                if isinstance(value, str):
                    ET.SubElement(p, _q("ssv:String"), {"value": value})
                elif isinstance(value, bool):
                    ET.SubElement(p, _q("ssv:Boolean"), {"value": str(value).lower()})
                elif isinstance(value, int):
                    ET.SubElement(p, _q("ssv:Integer"), {"value": str(value)})
                else:
                    ET.SubElement(p, _q("ssv:Real"), {"value": repr(float(value))})
    conn_el = ET.SubElement(system, _q("ssd:Connections"))
    for a, b, c, d in connections:
        ET.SubElement(
            conn_el,
            _q("ssd:Connection"),
            {"startElement": a, "startConnector": b, "endElement": c, "endConnector": d},
        )
    if units:
        defs = ET.SubElement(root, _q("ssd:Units"))
        for unit in sorted(units):
            u = ET.SubElement(defs, _q("ssc:Unit"), {"name": unit})
            ET.SubElement(u, _q("ssc:BaseUnit"), {k: str(v) for k, v in UNITS[unit].items()})
    if stop_time is not None:
        ET.SubElement(
            root,
            _q("ssd:DefaultExperiment"),
            {"startTime": "0.0", "stopTime": repr(float(stop_time))},
        )
    tree = ET.ElementTree(root)
    ET.indent(tree)
    # whole or not at all: the workers of a coupled batch write the shipped systems while
    # others read them (a reader saw an empty file under load)
    return atomic_write(path, lambda tmp: tree.write(tmp, encoding="utf-8", xml_declaration=True))
