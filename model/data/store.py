"""The compact on-disk dataset format (version 1).

A dataset folder ``DIR`` holds::

    DIR/meta.json             {"format": 1, "category", "source": "procedural"|"import", "seed", ...}
    DIR/train.txt val.txt test.txt   shape ids, one per line (the split files)
    DIR/failures.json         files that could not be processed, each with its reason
    DIR/shapes/<id>/mesh.ply     the watertight, normalized mesh (binary PLY)
    DIR/shapes/<id>/samples.npz  points (P, 3) float32: P/2 near the surface (sigma 0.015), P/2
                                 wide (sigma 0.2); occ (ceil(P/8),) uint8 packed bits
    DIR/shapes/<id>/views.npz    the 120 training views (``cameras.training_views()`` order):
                                 sketch (120, 256, 32) uint8, packed bits along the row, 1 = stroke
                                 depth  (120, 256, 256) uint16, depth * 65535 (65535 = background)
                                 normal (120, 256, 256, 3) int8, camera-space normal * 127
    DIR/shapes/<id>/info.json    {"id", "subtype", "seed" | "source_file", ...}

``info.json`` is written last, so a shape folder without it is incomplete (an interrupted build)
and is redone by the next ``data build``/``data import``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh

FORMAT_VERSION = 1
SPLITS = ("train", "val", "test")


def shape_dir(root: Path, shape_id: str) -> Path:
    return Path(root) / "shapes" / shape_id


def is_complete(root: Path, shape_id: str) -> bool:
    return (shape_dir(root, shape_id) / "info.json").exists()


def _new_file_mode() -> int:
    """The permission bits a plain ``open(path, "w")`` gives a new file: 0o666 less the umask."""
    try:  # Linux: read it without changing it
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename, so a
    crash leaves either the old file or the new one, never half of one. The file gets the
    permissions of the one it replaces, or a new file's (the umask's); a folder at ``path`` is an
    ``IsADirectoryError`` naming it."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {path}: it is a folder")
    try:
        mode = path.stat().st_mode & 0o7777
    except OSError:
        mode = _new_file_mode()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    except OSError as e:  # the folder's fault: say so without the temporary file's name
        raise type(e)(f"cannot write {path}: {e.strerror or e} (in the folder {path.parent})") from e
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, mode)  # mkstemp's file is 0600
        os.replace(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError):  # a full disk, a file in the way: named without the temporary file
            raise type(e)(f"cannot write {path}: {e.strerror or e}") from e
        raise


def missing_folder(folder) -> str:
    """Why files cannot be written into ``folder``, which is not a folder: "the folder F does not exist", or, where
    a file has that name, "F is a file, not a folder"."""
    f = Path(folder)
    return f"{f} is a file, not a folder" if f.exists() else f"the folder {f} does not exist"


def refuse_overwriting(out, inputs, what: str = "the output") -> None:
    """A ``ValueError`` when writing ``out`` would replace one of ``inputs``: ``out`` is one of them,
    or lies inside one that is a folder (a session's, a run's). Paths are compared resolved."""
    o = Path(out).resolve()
    for inp in inputs:
        if inp is None:
            continue
        i = Path(inp).resolve()
        if o == i or (i.is_dir() and i in o.parents):
            where = f"that would replace the input {inp}" if o == i else \
                f"it is inside the input folder {inp} (its files could be replaced)"
            raise ValueError(f"will not write {what} to {out}: {where}; choose another place")


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
"""The image files the headless commands write (by suffix)."""


def check_image_path(path) -> Path:
    """``path`` as a ``Path`` if an image can be written there by its name (checked before a
    command's work): a ``ValueError`` for a suffix not in ``IMAGE_SUFFIXES`` or a folder."""
    path = Path(path)
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise ValueError(f"cannot write the image {path}: unknown image type {path.suffix or '(no suffix)'!r} "
                         f"(use one of {', '.join(IMAGE_SUFFIXES)})")
    if path.is_dir():
        raise ValueError(f"cannot write the image {path}: it is a folder")
    return path


def write_image(path: Path, img: np.ndarray, params=()) -> Path:
    """Write an OpenCV image (BGR or grey uint8) to ``path`` (format by its suffix, one of
    ``IMAGE_SUFFIXES``; ``params`` as ``cv2.imencode`` takes them), atomically; a bad suffix, a folder
    at ``path`` or an unwritable place is an error naming the path (never a silent no-op)."""
    import cv2

    path = check_image_path(path)
    ok, buf = cv2.imencode(path.suffix.lower(), img, list(params))
    if not ok:  # pragma: no cover - OpenCV encodes uint8 images of these types
        raise ValueError(f"cannot encode the image {path}")
    atomic_write_bytes(path, buf.tobytes())
    return path


def write_json(path: Path, obj) -> None:
    atomic_write_bytes(path, json.dumps(obj, indent=1, sort_keys=True).encode())


def read_json(path: Path):
    return json.loads(Path(path).read_text())


def _npz_bytes(**arrays) -> bytes:
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def write_shape(root: Path, shape_id: str, mesh: trimesh.Trimesh, points: np.ndarray, occ: np.ndarray,
                sketches: np.ndarray, depths: np.ndarray, normals: np.ndarray, info: dict) -> None:
    """Write one shape's files; ``info.json`` last (the completion marker)."""
    d = shape_dir(root, shape_id)
    d.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(d / "mesh.ply", mesh.export(file_type="ply"))
    write_samples(root, shape_id, points, occ)
    atomic_write_bytes(d / "views.npz", _npz_bytes(
        sketch=np.packbits(sketches > 0.5, axis=-1),
        depth=np.round(np.clip(depths, 0, 1) * 65535).astype(np.uint16),
        normal=np.round(np.clip(normals, -1, 1) * 127).astype(np.int8),
    ))
    write_json(d / "info.json", dict(info, id=shape_id, format=FORMAT_VERSION))


def write_samples(root: Path, shape_id: str, points: np.ndarray, occ: np.ndarray) -> None:
    """One shape's labelled query points, ``samples.npz`` (occupancy bit-packed)."""
    atomic_write_bytes(shape_dir(root, shape_id) / "samples.npz",
                       _npz_bytes(points=points.astype(np.float32), occ=np.packbits(occ.astype(bool)),
                                  n=np.int64(len(points))))


def load_mesh(root: Path, shape_id: str) -> trimesh.Trimesh:
    return trimesh.load(shape_dir(root, shape_id) / "mesh.ply", process=False, force="mesh")


def load_samples(root: Path, shape_id: str) -> tuple[np.ndarray, np.ndarray]:
    """``(points (P, 3) float32, occ (P,) bool)``."""
    z = np.load(shape_dir(root, shape_id) / "samples.npz")
    n = int(z["n"])
    return z["points"], np.unpackbits(z["occ"])[:n].astype(bool)


class Views:
    """Lazy access to one shape's 120 precomputed views (the npz is read once)."""

    def __init__(self, root: Path, shape_id: str):
        z = np.load(shape_dir(root, shape_id) / "views.npz")
        self._sketch, self._depth, self._normal = z["sketch"], z["depth"], z["normal"]

    def __len__(self) -> int:
        return len(self._depth)

    def sketch(self, i: int) -> np.ndarray:
        """(256, 256) float32, 1 = stroke."""
        return np.unpackbits(self._sketch[i], axis=-1).astype(np.float32)

    def depth(self, i: int) -> np.ndarray:
        """(256, 256) float32 in [0, 1], 1 = background."""
        return self._depth[i].astype(np.float32) / 65535.0

    def normal(self, i: int) -> np.ndarray:
        """(256, 256, 3) float32 camera-space normals."""
        return self._normal[i].astype(np.float32) / 127.0


def read_split(root: Path, split: str) -> list[str]:
    """The shape ids ``split``'s file lists, each once, in the file's order (none without the file)."""
    p = Path(root) / f"{split}.txt"
    if not p.exists():
        return []
    try:
        text = p.read_text()
    except UnicodeDecodeError as e:
        raise ValueError(f"{p} is not a split file (not text: {e.reason} at byte {e.start})") from e
    return list(dict.fromkeys(s for s in text.split() if s))


def split_overlap(root: Path) -> str | None:
    """A notice naming the shapes that ``root``'s split files list in more than one split (a hand-edited
    file, or a test fixture that evaluates on a training shape on purpose), or None: such a shape's test
    figures come from a shape the model was trained on."""
    seen: dict[str, list[str]] = {}
    for name in SPLITS:
        for sid in read_split(root, name):
            seen.setdefault(sid, []).append(name)
    both = {sid: names for sid, names in seen.items() if len(names) > 1}
    if not both:
        return None
    shown = ", ".join(f"{sid} ({' and '.join(n + '.txt' for n in names)})" for sid, names in list(both.items())[:5])
    more = f" and {len(both) - 5} more" if len(both) > 5 else ""
    return (f"{root}: {len(both)} shape{'s are' if len(both) > 1 else ' is'} in more than one split: {shown}{more}; "
            "figures measured on a shape that was trained on say little about new shapes")


def write_splits(root: Path, splits: dict[str, list[str]]) -> None:
    for name in SPLITS:
        atomic_write_bytes(Path(root) / f"{name}.txt", ("\n".join(splits.get(name, [])) + "\n").encode())
