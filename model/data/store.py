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


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename, so a
    crash leaves either the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
    p = Path(root) / f"{split}.txt"
    return [s for s in p.read_text().split() if s] if p.exists() else []


def write_splits(root: Path, splits: dict[str, list[str]]) -> None:
    for name in SPLITS:
        atomic_write_bytes(Path(root) / f"{name}.txt", ("\n".join(splits.get(name, [])) + "\n").encode())
