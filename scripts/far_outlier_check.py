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
import math
import sys
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.shapes import importer as I  # noqa: E402


def vertex_margin(mesh) -> float:
    """The largest vertex distance from the vertex bulk box (``_far_vertices``'s), in bulk diagonals."""
    v = np.asarray(mesh.vertices, np.float64)
    n = len(v)
    t = max(I.FAR_FEW, math.ceil(0.01 * n))
    if n <= 2 * t + 1:
        return 0.0
    s = np.sort(v, axis=0)
    lo, hi = s[t], s[n - 1 - t]
    bulk = float(np.linalg.norm(hi - lo))
    return float(I._box_gap(lo, hi, v, v).max() / bulk) if bulk > 0 else 0.0


def piece_margin(mesh) -> float:
    """The largest piece distance from the pieces' bulk box (``_far_pieces``'s), in bulk diagonals."""
    v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces)
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(f))
    k = int(labels.max()) + 1
    if k < 2:
        return 0.0
    area = np.bincount(labels, weights=mesh.area_faces, minlength=k)
    plo, phi = np.full((k, 3), np.inf), np.full((k, 3), -np.inf)
    np.minimum.at(plo, labels, v[f].min(axis=1))
    np.maximum.at(phi, labels, v[f].max(axis=1))
    order = np.argsort(-area, kind="stable")
    main = order[: int(np.searchsorted(np.cumsum(area[order]), 0.9 * area.sum())) + 1]
    lo, hi = plo[main].min(axis=0), phi[main].max(axis=0)
    bulk = float(np.linalg.norm(hi - lo))
    return float(I._box_gap(lo, hi, plo, phi).max() / bulk) if bulk > 0 else 0.0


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
