"""Build every floatover FMU with pythonfmu and write a manifest.

    floatover build-fmus [--out fmus/]

Each FMU carries a copy of the pure-Python ``floatover_fmu`` package (physics, hydro
databases) in its resources, so it runs in any FMI 2.0 host whose Python has numpy,
scipy, xarray and netCDF4. ``manifest.json`` lists name, file, sha256 and variables
(name, causality, variability, start, description) of each FMU.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

PACKAGE = Path(__file__).resolve().parent
SLAVES = {
    "Barge": PACKAGE / "slaves" / "floatover_barge.py",
    "Deck": PACKAGE / "slaves" / "floatover_deck.py",
    "LMUContact": PACKAGE / "slaves" / "floatover_lmu.py",
    "Mooring": PACKAGE / "slaves" / "floatover_mooring.py",
}
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True, "needsExecutionTool": True}


def _package_copy(tmp: Path) -> Path:
    """A clean copy of the package (no caches, no regeneration script) to embed."""
    dest = tmp / "floatover_fmu"
    shutil.copytree(
        PACKAGE, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "make_databases.py")
    )
    return dest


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
    import os

    from pythonfmu import FmuBuilder

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"fmus": {}}
    with (
        tempfile.TemporaryDirectory(prefix="floatover_build_") as tmp,
        tempfile.TemporaryDirectory(prefix=".build-", dir=out) as stage,
    ):
        package = _package_copy(Path(tmp))
        for name, script in SLAVES.items():
            if names and name not in names:
                continue
            built = FmuBuilder.build_FMU(
                script, dest=Path(stage) / f"{name}.fmu", project_files=[package], **OPTIONS
            )
            manifest["fmus"][name] = {
                "file": built.name,
                "sha256": sha256(built),
                "variables": variables(built),
            }
            os.replace(built, out / built.name)
        from orchestrator import __version__

        manifest["floatover_version"] = __version__
        staged = Path(stage) / "manifest.json"
        staged.write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(staged, out / "manifest.json")
    return manifest


def ensure_fmus(out: str | Path = "fmus") -> Path:
    """Build the FMUs into ``out`` unless a manifest there matches the files and the sources."""
    out = Path(out)
    manifest = out / "manifest.json"
    if manifest.exists():
        data = json.loads(manifest.read_text())
        if all(
            (out / v["file"]).exists() and sha256(out / v["file"]) == v["sha256"]
            for v in data["fmus"].values()
        ) and len(data["fmus"]) == len(SLAVES):
            newest_source = max(p.stat().st_mtime for p in PACKAGE.rglob("*.py"))
            if manifest.stat().st_mtime >= newest_source:
                return out
    build_fmus(out)
    return out
