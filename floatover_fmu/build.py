"""Build every floatover FMU with pythonfmu and write a manifest.

    floatover build-fmus [--out fmus/]

Each FMU carries its own copy of the pure-Python ``floatover_fmu`` package (physics,
hydro databases) in its resources, under a name unique to that FMU and its source
(``floatover_fmu_barge_<hash>``; the slave module is ``floatover_barge_<hash>``). So
any number of FMUs, built from any sources, load into one interpreter side by side,
each running its own embedded code, never the host's installed package or another
FMU's copy.

On Linux the FMU's binary is a small loader compiled here with the system C compiler
(``floatover_fmu/loader/fmi2_loader.c``, against the FMI 2.0 headers fmpy ships): it
starts a Python interpreter when the host has none, then forwards every call to
pythonfmu's export library (shipped beside it as ``<model>_pythonfmu.so``). The
interpreter is found at load time: ``$FLOATOVER_PYTHON`` (and ``$FLOATOVER_LIBPYTHON``),
else the active virtual environment's, else ``python3.X`` on ``$PATH`` (the loader's
header has the search); nothing of the builder's paths is compiled in. Without a compiler
the build warns and ships pythonfmu's binary alone, which loads in Python hosts only.

Builds are reproducible: the embedded package name, the GUID (uuid5) and the version
(package version + source hash) derive from the source hash, the generation date is
fixed, and the archive's entries are sorted with fixed timestamps. Two builds of the
same source with the same toolchain and Python version are identical to the byte, in
any folder and from any interpreter.

``manifest.json`` lists name, file, sha256 and variables (name, causality, variability,
start, unit, description) of each FMU, and the source hash they were built from.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import warnings
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from floatover_fmu import __version__

PACKAGE = Path(__file__).resolve().parent
SLAVES = {
    "Barge": PACKAGE / "slaves" / "floatover_barge.py",
    "Deck": PACKAGE / "slaves" / "floatover_deck.py",
    "LMUContact": PACKAGE / "slaves" / "floatover_lmu.py",
    "Mooring": PACKAGE / "slaves" / "floatover_mooring.py",
    "Fender": PACKAGE / "slaves" / "floatover_fender.py",
    "MatingDeck": PACKAGE / "slaves" / "floatover_mating_deck.py",
    "Jacking": PACKAGE / "slaves" / "floatover_jacking.py",
}
LOADER = PACKAGE / "loader" / "fmi2_loader.c"
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True, "needsExecutionTool": True}
#: not embedded: the builder itself, the loader's source and the database generators
_NOT_EMBEDDED = (
    "__pycache__",
    "*.pyc",
    "build.py",
    "loader",
    "make_databases.py",
    "make.py",
    "_build.py",
)
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_NAME = re.compile(r"\bfloatover_fmu\b")


class BuildError(RuntimeError):
    """An FMU cannot be built."""


def _embedded_files() -> list[Path]:
    ignore = shutil.ignore_patterns(*_NOT_EMBEDDED)
    files = []
    for folder, dirs, names in os.walk(PACKAGE):
        skipped = ignore(folder, dirs + names)
        dirs[:] = sorted(d for d in dirs if d not in skipped)
        files += [Path(folder) / n for n in sorted(names) if n not in skipped]
    return sorted(files, key=lambda p: p.relative_to(PACKAGE).as_posix())


def source_hash() -> str:
    """sha256 of everything an FMU is made of: the embedded files, the loader source,
    the package and pythonfmu versions."""
    import pythonfmu

    h = hashlib.sha256(f"floatover {__version__}; pythonfmu {pythonfmu.__version__}\n".encode())
    for path in [*_embedded_files(), LOADER]:
        h.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def identity(name: str, digest: str) -> dict:
    """Names, GUID and version of the FMU ``name`` built from the source ``digest``."""
    short = digest[:12]
    return {
        "package": f"floatover_fmu_{name.lower()}_{short}",
        "module": f"{SLAVES[name].stem}_{short}",
        "guid": str(uuid.uuid5(uuid.NAMESPACE_URL, f"floatover/{name}/{digest}")),
        "version": f"{__version__}+{short}",
    }


def _embed(src: Path, ident: dict, digest: str, name: str) -> Path:
    """The package under its unique name and the slave script importing it, in ``src``."""
    dest = src / ident["package"]
    for path in _embedded_files():
        target = dest / path.relative_to(PACKAGE)
        target.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".py":
            target.write_text(_NAME.sub(ident["package"], path.read_text()))
        else:
            shutil.copyfile(path, target)
    (dest / "_build.py").write_text(
        f'"""Identity of this embedded copy (written by the FMU builder)."""\n\n'
        f"FMU = {name!r}\nSOURCE_HASH = {digest!r}\n"
        f"GUID = {ident['guid']!r}\nVERSION = {ident['version']!r}\n"
    )
    script = src / f"{ident['module']}.py"
    script.write_text(_NAME.sub(ident["package"], SLAVES[name].read_text()))
    return script


def compile_loader(out: Path) -> Path | None:
    """The loader library, or None (with a warning) when it cannot be compiled here."""
    import fmpy

    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        warnings.warn(
            "no C compiler (cc): the FMUs get pythonfmu's binary alone, which loads in "
            "Python hosts only",
            stacklevel=2,
        )
        return None
    command = [
        cc,
        "-shared",
        "-fPIC",
        "-O2",
        "-std=c99",
        f"-I{Path(fmpy.__file__).parent / 'c-code'}",
        # the Python version the units need, not where the builder's Python is: the loader
        # finds it at load time, so a build is the same bytes in any folder, from any
        # interpreter of one version
        f"-DFLOATOVER_PYTHON_VERSION={json.dumps(sysconfig.get_python_version())}",
        f"-ffile-prefix-map={PACKAGE.parent}=.",
        "-o",
        str(out),
        str(LOADER),
        "-ldl",
        "-lpthread",
    ]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        warnings.warn(
            f"the FMU loader did not compile ({cc}: {done.stderr.strip()[:500]}); the FMUs "
            "get pythonfmu's binary alone, which loads in Python hosts only",
            stacklevel=2,
        )
        return None
    return out


def _generation_tool(xml: bytes) -> bytes:
    """The model description's ``generationTool``: floatover, which wrote the unit and
    its loader, and the pythonfmu that exported it (pythonfmu names itself alone)."""
    import re
    from importlib.metadata import version

    from floatover_fmu import __version__

    tool = f"floatover {__version__} (pythonfmu {version('pythonfmu')})"
    return re.sub(rb'generationTool="[^"]*"', f'generationTool="{tool}"'.encode(), xml, count=1)


#: the FMU's variables as its loader checks calls against them (see the loader's header)
VARIABLES_FILE = "resources/floatover_variables.txt"
#: a variable's kind letter in it
_KINDS = {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}


def variables_table(xml: bytes) -> bytes:
    """One line per variable of a model description, ``<valueReference> <kind> <set>
    <partner>``: the kind ``R``, ``I``, ``B`` or ``S``; when a host may set it, ``a``
    (always: an input or a tunable parameter), ``i`` (before initialisation ends: a fixed
    parameter) or ``n`` (never: an output, a calculated parameter, a local); and the value
    reference of its first derivative's variable, or -1: an input ``X``'s rate input
    ``dX`` (what ``fmi2SetRealInputDerivatives`` sets), an output ``X``'s ``X_rate`` (what
    ``fmi2GetRealOutputDerivatives`` reads)."""
    import xml.etree.ElementTree as ET

    variables = list(ET.fromstring(xml).iter("ScalarVariable"))
    by_name = {v.get("name"): v for v in variables}

    def partner(v):
        name, causality = v.get("name"), v.get("causality", "local")
        other = by_name.get(f"d{name}" if causality == "input" else f"{name}_rate")
        if (
            other is None
            or other.get("causality") != causality
            or causality
            not in (
                "input",
                "output",
            )
        ):
            return -1
        return int(other.get("valueReference"))

    lines = []
    for v in variables:
        kind = next(_KINDS[c.tag] for c in v if c.tag in _KINDS)
        causality = v.get("causality", "local")
        variability = v.get("variability", "continuous")
        if causality == "input" or (causality == "parameter" and variability == "tunable"):
            when = "a"
        elif causality == "parameter":
            when = "i"
        else:
            when = "n"
        lines.append(f"{int(v.get('valueReference'))} {kind} {when} {partner(v)}")
    return ("\n".join(lines) + "\n").encode()


def _repack(fmu: Path, name: str, loader: Path | None):
    """Sorted entries with fixed dates; on Linux the loader as the FMU's binary. Without
    the loader the standard input and output derivatives are not offered (pythonfmu's
    library has no such calls): their flags come out of the model description, and a
    master sets the rate inputs instead."""
    with zipfile.ZipFile(fmu) as z:
        entries = {i.filename: z.read(i) for i in z.infolist() if not i.is_dir()}
    xml = _generation_tool(entries["modelDescription.xml"])
    if loader is None:
        xml = re.sub(rb'\s(canInterpolateInputs|maxOutputDerivativeOrder)="[^"]*"', b"", xml)
    entries["modelDescription.xml"] = xml
    entries[VARIABLES_FILE] = variables_table(entries["modelDescription.xml"])
    binary = f"binaries/linux64/{name}.so"
    if loader is not None and binary in entries:
        entries[f"binaries/linux64/{name}_pythonfmu.so"] = entries[binary]
        entries[binary] = loader.read_bytes()
    tmp = fmu.with_suffix(".repack")
    with zipfile.ZipFile(tmp, "w") as z:
        for arcname in sorted(entries):
            info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix permissions below
            mode = 0o755 if arcname.startswith("binaries/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            z.writestr(info, entries[arcname])
    os.replace(tmp, fmu)


def _forget(src: Path, ident: dict):
    """Drop the build's copy from this interpreter: the FMUs import their own."""
    for key in [
        k for k in sys.modules if k == ident["module"] or k.split(".")[0] == ident["package"]
    ]:
        del sys.modules[key]
    while str(src) in sys.path:
        sys.path.remove(str(src))


def ports(name: str, dofs: str | None = None) -> list[tuple]:
    """Inputs and outputs of the FMU ``name`` as ``(variable, causality, type, unit)``,
    in registration order, from its slave's declarations (no build needed); with ``dofs``
    (a DOF set) those a system in that DOF set uses, not the larger sets' alone."""
    import importlib

    from floatover_fmu.models.parameters import DOF_SETS
    from floatover_fmu.si_units import unit_of

    module = importlib.import_module(f"floatover_fmu.slaves.{SLAVES[name].stem}")
    slave = getattr(module, name)(instance_name="ports")
    order = list(DOF_SETS)
    largest = order.index(dofs) if dofs is not None else len(order)

    def used(v):
        least = slave.dof_sets.get(v.name)
        return least is None or order.index(least) <= largest

    return [
        (
            v.name,
            v.causality.name,
            type(v).__name__,
            unit_of(v.description) if type(v).__name__ == "Real" else None,
        )
        for v in slave.vars.values()
        if v.causality.name in ("input", "output") and used(v)
    ]


def variables(fmu: Path) -> list[dict]:
    """The scalar variables of an FMU's modelDescription.xml."""
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.iter("ScalarVariable"):
        typed = next(iter(sv))
        out.append(
            {
                "name": sv.get("name"),
                "valueReference": int(sv.get("valueReference")),
                "causality": sv.get("causality"),
                "variability": sv.get("variability"),
                "type": typed.tag,
                "start": typed.get("start"),
                "unit": typed.get("unit"),
                "description": sv.get("description"),
            }
        )
    return out


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build_fmus(out: str | Path = "fmus", names=None) -> dict:
    """Build the FMUs into ``out`` and write ``out/manifest.json``; return the manifest.

    Each FMU is built in a private folder and renamed into ``out``, and the manifest is
    written last the same way, so processes building or reading concurrently never see a
    partial file.
    """
    from pythonfmu import FmuBuilder

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    digest = source_hash()
    manifest = {"floatover_version": __version__, "source_hash": digest, "fmus": {}}
    with (
        tempfile.TemporaryDirectory(prefix="floatover_build_") as tmp,
        tempfile.TemporaryDirectory(prefix=".build-", dir=out) as stage,
    ):
        loader = compile_loader(Path(tmp) / "loader.so")
        for name in SLAVES:
            if names and name not in names:
                continue
            ident = identity(name, digest)
            src = Path(tmp) / name
            src.mkdir()
            script = _embed(src, ident, digest, name)
            try:
                built = FmuBuilder.build_FMU(
                    script,
                    dest=Path(stage) / f"{name}.fmu",
                    project_files=[src / ident["package"]],
                    **OPTIONS,
                )
            finally:
                _forget(src, ident)
            _repack(built, name, loader)
            manifest["fmus"][name] = {
                "file": built.name,
                "sha256": sha256(built),
                "guid": ident["guid"],
                "version": ident["version"],
                "loader": loader is not None,
                "variables": variables(built),
            }
            os.replace(built, out / built.name)
        staged = Path(stage) / "manifest.json"
        staged.write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(staged, out / "manifest.json")
    return manifest


def ensure_fmus(out: str | Path = "fmus") -> Path:
    """Build the FMUs into ``out`` unless its manifest is of this source and every file
    it lists is there with its recorded hash. Processes sharing ``out`` (test workers,
    batch workers) take turns: the first builds while the others wait on ``out/.lock``,
    then find the build current; without the lock two of them rewrote the same files at
    once, and a third loaded an FMU half written."""
    import fcntl

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return _ensure_fmus(out)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _ensure_fmus(out: Path) -> Path:
    manifest = out / "manifest.json"
    try:
        data = json.loads(manifest.read_text())
        current = (
            data.get("source_hash") == source_hash()
            and set(data["fmus"]) == set(SLAVES)
            and all(sha256(out / v["file"]) == v["sha256"] for v in data["fmus"].values())
        )
    except (OSError, ValueError, KeyError, TypeError):
        current = False
    if not current:
        build_fmus(out)
    return out
