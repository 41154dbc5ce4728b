"""How far ``model.shapes.importer.far_outliers`` is from firing on meshes that have no outliers: the real meshes of
../shared/realval (read Y up and Z up; never copied into the project) and procedural shapes. Prints, per set, the
largest distance of a vertex from the vertex bulk box and of a piece from the pieces' bulk box, each in bulk
diagonals (either fires above 1, with its area condition), and the meshes it fired on (none expected).

    .venv/bin/python scripts/far_outlier_check.py [--realval ../shared/realval] [--chairs 150] [--airplanes 1000]
        [--animals 150]
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.shapes import importer as I  # noqa: E402


def vertex_margin(mesh) -> float:
    """The largest vertex distance from the vertex bulk box (``importer.vertex_bulk``), in bulk diagonals."""
    v = np.asarray(mesh.vertices, np.float64)
    box = I.vertex_bulk(v)
    return 0.0 if box is None else float(I.box_gap(box[0], box[1], v, v).max() / box[2])


def piece_margin(mesh) -> float:
    """The largest piece distance from the pieces' bulk box (``importer.piece_bulk``), in bulk diagonals."""
    pieces = I.piece_bulk(mesh, np.asarray(mesh.vertices, np.float64))
    if pieces is None:
        return 0.0
    _, _, plo, phi, lo, hi, bulk = pieces
    return float(I.box_gap(lo, hi, plo, phi).max() / bulk)


def report(name: str, meshes) -> None:
    vm = pm = 0.0
    fired, n = [], 0
    for label, mesh in meshes:
        n += 1
        vm, pm = max(vm, vertex_margin(mesh)), max(pm, piece_margin(mesh))
        if I.far_outliers(mesh) is not None:
            fired.append(label)
    print(f"{name}: {n} meshes, largest vertex margin {vm:.3f}, largest piece margin {pm:.3f} bulk diagonals; "
          f"fired on {fired or 'none'}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realval", default=str(Path(__file__).resolve().parents[2] / "shared" / "realval"))
    ap.add_argument("--chairs", type=int, default=150)
    ap.add_argument("--airplanes", type=int, default=1000)
    ap.add_argument("--animals", type=int, default=150)
    a = ap.parse_args(argv)
    paths = sorted(glob.glob(str(Path(a.realval) / "*" / "*.obj")))
    if paths:
        report("realval", ((f"{Path(p).name} ({up} up)", I.load_mesh_file(p, up)) for p in paths for up in ("y", "z")))
    else:
        print(f"no meshes under {a.realval}: real meshes skipped")
    from model.shapes import generate

    for category, count in (("chair", a.chairs), ("airplane", a.airplanes), ("animal", a.animals)):
        if count:
            report(f"{category} (seeds 0-{count - 1})", ((seed, generate(category, seed)[0]) for seed in range(count)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
