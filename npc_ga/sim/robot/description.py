"""Read a robot description (URDF, SDF, MJCF) as text, and build a DART skeleton from that text.

The text, not the file, is what a run carries: a worker on another machine
builds the skeleton from the run description with no file of its own. The base
path travels with it only to resolve relative mesh names where the files exist
(rendering); the simulator's own text needs no mesh (npc_ga.sim.robot.prepare).

`package://NAME/rest` URIs resolve through the user's package directories and,
for NAME = example-robot-data, through the installed example-robot-data wheel.
"""

from __future__ import annotations

import importlib.metadata
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from npc_ga.sim.robot.errors import ModelError

FORMATS = ("urdf", "sdf", "mjcf")
EXAMPLE_ROBOT_DATA = "example-robot-data"


@dataclass(frozen=True)
class Description:
    """A robot description as text.

    Attributes:
        format: one of FORMATS.
        text: the whole description.
        base: the file it came from (an absolute path), so that relative mesh names resolve.
        packages: ((name, directory), ...) that `package://name/...` URIs resolve through.
        source: the file as the user named it (for error messages).
    """

    format: str
    text: str
    base: str
    packages: tuple = field(default=())
    source: str = ""

    def to_dict(self) -> dict:
        """Return the description as plain JSON-able data (to travel inside a run description)."""
        return {
            "format": self.format,
            "text": self.text,
            "base": self.base,
            "packages": [list(p) for p in self.packages],
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Description:
        """Rebuild a description from to_dict's data."""
        return cls(
            data["format"],
            data["text"],
            data["base"],
            tuple((str(n), str(d)) for n, d in data.get("packages", ())),
            data.get("source", ""),
        )


def example_robot_data_dir() -> Path | None:
    """Return the installed example-robot-data wheel's share directory (the package's root), or None."""
    try:
        dist = importlib.metadata.distribution(EXAMPLE_ROBOT_DATA)
    except importlib.metadata.PackageNotFoundError:
        return None
    path = Path(dist.locate_file(f"cmeel.prefix/share/{EXAMPLE_ROBOT_DATA}"))
    return path if path.is_dir() else None


def package_directories(package_dirs=()) -> tuple:
    """Return ((name, directory), ...) for the user's package directories and the installed wheel.

    Each entry of `package_dirs` is `NAME=DIR` (DIR is package NAME) or `DIR`:
    DIR is a package named after its last component, and each sub-directory of DIR
    that holds a package.xml is a package too (as on ROS_PACKAGE_PATH).
    """
    out = []
    for entry in package_dirs:
        entry = str(entry)
        name, sep, directory = entry.partition("=")
        if sep and name and "/" not in name:
            out.append((name, str(Path(directory).expanduser().resolve())))
            continue
        path = Path(entry).expanduser().resolve()
        out.append((path.name, str(path)))
        if path.is_dir():
            out += [(p.parent.name, str(p.parent)) for p in sorted(path.glob("*/package.xml"))]
    erd = example_robot_data_dir()
    if erd is not None and EXAMPLE_ROBOT_DATA not in {n for n, _ in out}:
        out.append((EXAMPLE_ROBOT_DATA, str(erd)))
    return tuple(out)


def resolve_uri(uri: str, packages=(), base: str | None = None) -> Path:
    """Return the file that a description's URI names: `package://`, `file://`, absolute or relative to `base`.

    Raises:
        FileNotFoundError: the package is unknown or the file does not exist; the text says which.
    """
    if uri.startswith("package://"):
        name, _, rest = uri[len("package://") :].partition("/")
        dirs = [d for n, d in packages if n == name]
        if not dirs:
            known = ", ".join(sorted({n for n, _ in packages})) or "none"
            raise FileNotFoundError(f"package {name!r} is unknown (known packages: {known}; add model.package_dirs)")
        for d in dirs:
            if (Path(d) / rest).is_file():
                return Path(d) / rest
        raise FileNotFoundError(f"{uri} does not exist (package {name!r} is {dirs[0]})")
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri).expanduser()
    if not path.is_absolute() and base:
        path = Path(base).parent / path
    if not path.is_file():
        raise FileNotFoundError(f"{uri} does not exist" + (f" ({path})" if str(path) != uri else ""))
    return path


def read_description(fmt: str, path: str, package_dirs=()) -> Description:
    """Read a description file (a path or a package:// URI) as text.

    Raises:
        ModelError: an unknown format, a missing or unreadable file.
    """
    if fmt not in FORMATS:
        raise ModelError(path, "", f"unknown description format {fmt!r}: one of {FORMATS}")
    packages = package_directories(package_dirs)
    try:
        file = resolve_uri(str(path), packages)
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(path, "", f"cannot read the file: {exc}") from exc
    return Description(fmt, text, str(file.resolve()), packages, str(path))


def build_skeleton(desc: Description, text: str | None = None):
    """Build the DART skeleton of a description (its text, or `text` in its place), with a free root joint.

    URDF goes through DartLoader.parseSkeletonString, so no file is needed; SDF
    through SdfParser from a temporary copy of the text. MJCF is refused: dartpy
    6.20's MjcfParser welds the root body to the world (a <freejoint/> is read as
    a WeldJoint), so nothing could walk.

    Raises:
        ModelError: DART cannot build the description.
    """
    import dartpy as dart

    text = desc.text if text is None else text
    where = desc.source or desc.base
    if desc.format == "mjcf":
        raise ModelError(
            where,
            "",
            "MJCF cannot be simulated with dartpy 6.20: its MjcfParser welds the root body to the world "
            "(a <freejoint/> becomes a WeldJoint), so the robot has no floating base; convert it to URDF or SDF",
        )
    if desc.format == "urdf":
        loader = dart.utils.DartLoader()
        for name, directory in desc.packages:
            if os.path.isdir(directory):
                loader.addPackageDirectory(name, directory)
        skel = loader.parseSkeletonString(text, dart.common.Uri(desc.base))
    else:
        with tempfile.TemporaryDirectory(prefix="npc_ga_sdf_") as tmp:
            file = Path(tmp) / "model.sdf"
            file.write_text(text, encoding="utf-8")
            skel = dart.utils.SdfParser.readSkeleton(dart.common.Uri(str(file)))
    if skel is None:
        raise ModelError(where, "", f"DART could not build a skeleton from this {desc.format.upper()} (see its log)")
    return skel
