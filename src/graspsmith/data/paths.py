"""Paths that must stay inside their root: stored hand models and named assets.

A run directory is data that people share, so a crafted ``hand_model.xml`` must not make
MuJoCo read files elsewhere on the reader's machine (``<include file="/etc/...">``, a mesh
``file="../../secret.stl"``, ``meshdir="/"``), and a ``ycb:NAME`` object name must not
climb out of the YCB folder.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from graspsmith.errors import StoreError

#: MJCF ``<compiler>`` attributes that name folders for asset files.
_DIR_ATTRS = ("meshdir", "texturedir", "assetdir")
#: Attributes that name a file (mesh, texture, height field, skin, and ``<include>``/``<model>``).
_FILE_ATTRS = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")


def inside(root: str | os.PathLike, candidate: str | os.PathLike) -> bool:
    """True when ``candidate`` (symbolic links resolved) lies in ``root``."""
    try:
        return Path(candidate).resolve().is_relative_to(Path(root).resolve())
    except (OSError, RuntimeError):
        return False


def check_hand_model_paths(xml: str | os.PathLike, assets_dir: str = "hand_assets") -> None:
    """Refuse a stored hand model that reads any file outside ``<its folder>/assets_dir``.

    Checked before MuJoCo compiles it: no ``<include>`` (graspsmith never writes one), asset
    folders (``meshdir``, ``texturedir``, ``assetdir``) inside the run directory, and every
    ``file`` attribute resolving inside ``assets_dir``.

    Raises:
        StoreError: the file is not XML, or a path escapes (the message names it).
    """
    xml = Path(xml)
    run = xml.parent
    try:
        root = ET.parse(xml).getroot()
    except (ET.ParseError, OSError) as exc:
        raise StoreError(f"{xml} is not a readable MJCF file ({exc})") from exc
    assets = run / assets_dir
    dirs: dict[str, Path] = {}
    for comp in root.iter("compiler"):
        for a in _DIR_ATTRS:
            if a in comp.attrib:
                d = comp.attrib[a]
                if Path(d).is_absolute() or not inside(run, run / d):
                    raise StoreError(f"{xml}: <compiler {a}={d!r}> points outside the run directory "
                                     f"{run}; a stored hand model may read files only from {assets}")
                dirs[a] = run / d
    for el in root.iter():
        if el.tag in ("include", "model"):
            raise StoreError(f"{xml}: <{el.tag} file={el.attrib.get('file')!r}> is not allowed in a "
                             f"stored hand model (it may read files only from {assets})")
        for a in _FILE_ATTRS:
            f = el.attrib.get(a)
            if f is None:
                continue
            own = {"mesh": "meshdir", "skin": "meshdir", "texture": "texturedir"}.get(el.tag, "assetdir")
            base = dirs.get(own) or dirs.get("assetdir") or run
            if Path(f).is_absolute() or not inside(assets, base / f):
                raise StoreError(f"{xml}: <{el.tag} {a}={f!r}> reads a file outside {assets}; a "
                                 "stored hand model may read files only from there")


def check_name_inside(root: str | os.PathLike, name: str, what: str) -> Path:
    """``root / name`` when it stays inside ``root``.

    Raises:
        StoreError: ``name`` is absolute or climbs out (``..``, a symbolic link).
    """
    p = Path(root) / name
    if Path(name).is_absolute() or ".." in Path(name).parts or not inside(root, p):
        raise StoreError(f"{what} {name!r} leaves its folder {root}")
    return p


__all__ = ["check_hand_model_paths", "check_name_inside", "inside"]
