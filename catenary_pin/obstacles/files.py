"""Finding and reading scene and path files: a path, or the name of a bundled scene.

The bundled scenes (``workcell``, its path ``workcell_path``, ``shelf``; meshes beside them) are
the checkout's ``scenes/`` folder, shipped in the wheel as the package data
``catenary_pin/scenes``. :func:`resolve_file` takes a file that exists, else a bundled name;
:func:`read_json` reads UTF-8 JSON with every failure (unreadable, binary, Latin-1 or UTF-16
bytes, invalid or too deeply nested JSON) an :class:`~catenary_pin.InvalidArgumentError` that
names the argument.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from catenary_pin.errors import InvalidArgumentError

__all__ = ["SCENES_DIR", "bundled_scenes", "read_json", "resolve_file"]


def _scenes_dir() -> Path:
    """The bundled scenes: package data in an installed wheel (``catenary_pin/scenes``), the
    checkout's ``scenes/`` in an editable install (pyproject maps one to the other)."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "scenes", here.parent / "scenes"):
        if (candidate / "workcell.json").is_file():
            return candidate
    return here / "scenes"


SCENES_DIR = _scenes_dir()


def bundled_scenes() -> list[str]:
    """Names of the bundled scene and path files (``workcell``, ``workcell_path``, ``shelf``)."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.json"))


def resolve_file(name_or_path: str | os.PathLike, argument: str) -> Path:
    """A scene or path file by name or by path: an existing file, else a bundled one named
    ``name`` (``workcell``), ``name.json`` or ``scenes/name.json`` (the checkout's spelling, so
    that the README's commands run from an installed wheel too)."""
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise InvalidArgumentError(argument, f"expected a file name or a bundled name, got "
                                   f"{type(name_or_path).__name__}")
    p = Path(name_or_path)
    if p.is_file():
        return p
    stem = p.stem if p.suffix == ".json" else p.name
    if p.parent in (Path("."), Path("scenes")) and (SCENES_DIR / f"{stem}.json").is_file():
        return SCENES_DIR / f"{stem}.json"
    raise InvalidArgumentError(argument, f"no file {os.fspath(name_or_path)!r} and no bundled "
                               f"scene of that name (bundled: {', '.join(bundled_scenes())})")


def read_json(path: str | os.PathLike, argument: str) -> Any:
    """The parsed JSON of a UTF-8 file; unreadable, undecodable, invalid or too deeply nested
    content is an :class:`~catenary_pin.InvalidArgumentError` naming ``argument``."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InvalidArgumentError(argument, f"cannot read {p}: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InvalidArgumentError(argument, f"{p} is not UTF-8 text (byte {e.start}: "
                                   f"{raw[e.start:e.start + 1]!r}); scene and path files are "
                                   "UTF-8 JSON") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InvalidArgumentError(argument, f"{p} is not valid JSON: {e}") from None
    except RecursionError:
        raise InvalidArgumentError(argument, f"{p}: JSON nested too deeply") from None
