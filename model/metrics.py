"""The paper's metrics: volumetric IoU, Chamfer-L2 and normal consistency.

* IoU on ``n`` points uniform in the cube [-0.5, 0.5]^3 (100 k in the protocol), occupancy of both
  meshes labelled by ``model.data.occupancy.inside``;
* Chamfer-L2 = (accuracy^2 + completeness^2) / 2 with accuracy^2 the mean squared distance from
  ``n`` prediction surface samples to the reference surface samples, completeness^2 the other
  way round (100 k samples each in the protocol); tables report it x 10^-3;
* normal consistency = the mean over both directions of |n_p . n_q| between each sample's face
  normal and its nearest neighbour's (Occupancy Networks' definition).

An empty prediction scores IoU 0, NC 0 and the Chamfer distance of the reference to a single
point at the origin (a finite, bad value rather than NaN, so means stay defined).
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from .data.occupancy import inside, iou, uniform_points


def surface_samples(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points uniformly on the surface and their (n, 3) face normals."""
    pts, fid = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    return np.asarray(pts), np.asarray(mesh.face_normals[fid])


def chamfer_terms(pred: trimesh.Trimesh, ref: trimesh.Trimesh, n: int = 100_000, seed: int = 0) -> dict:
    """``{"acc2", "comp2", "nc"}``: accuracy^2 (prediction samples to the reference), completeness^2
    (reference samples to the prediction) and normal consistency; Chamfer-L2 is their mean."""
    rng = np.random.default_rng(seed)
    rp, rn = surface_samples(ref, n, rng)
    if pred is None or len(pred.faces) == 0:
        r2 = np.sum(rp**2, 1)  # the reference against a single point at the origin
        return {"acc2": float(r2.min()), "comp2": float(r2.mean()), "nc": 0.0}
    pp, pn = surface_samples(pred, n, rng)
    d_acc, i_acc = cKDTree(rp).query(pp, workers=-1)
    d_com, i_com = cKDTree(pp).query(rp, workers=-1)
    nc = 0.5 * (np.abs(np.sum(pn * rn[i_acc], 1)).mean() + np.abs(np.sum(rn * pn[i_com], 1)).mean())
    return {"acc2": float(np.mean(d_acc**2)), "comp2": float(np.mean(d_com**2)), "nc": float(nc)}


def chamfer_nc(pred: trimesh.Trimesh, ref: trimesh.Trimesh, n: int = 100_000, seed: int = 0) -> tuple[float, float]:
    """``(chamfer_l2, normal_consistency)`` between two meshes."""
    t = chamfer_terms(pred, ref, n, seed)
    return 0.5 * (t["acc2"] + t["comp2"]), t["nc"]


def volume_iou(pred: trimesh.Trimesh, ref: trimesh.Trimesh, n: int = 100_000, seed: int = 0,
               pred_occ=None) -> float:
    """IoU of two watertight meshes on ``n`` uniform points in the cube. ``pred_occ`` may give
    the prediction's occupancy directly (a function of (N, 3) points -> (N,) bool)."""
    pts = uniform_points(n, np.random.default_rng(seed))
    ref_occ = inside(ref, pts)
    if pred_occ is not None:
        p = np.asarray(pred_occ(pts), bool)
    elif pred is None or len(pred.faces) == 0:
        p = np.zeros(len(pts), bool)
    else:
        p = inside(pred, pts)
    return iou(p, ref_occ)


def mirror_iou(mesh: trimesh.Trimesh, n: int = 50_000, seed: int = 0) -> float:
    """IoU of a watertight mesh's inside with its own mirror image about x = 0, on ``n`` uniform
    points in the cube (1.0: mirror symmetric; the prior of ``Session.mirror``)."""
    pts = uniform_points(n, np.random.default_rng(seed))
    return iou(inside(mesh, pts), inside(mesh, pts * np.array([-1.0, 1.0, 1.0])))


def evaluate_mesh(pred: trimesh.Trimesh, ref: trimesh.Trimesh, n: int = 100_000, seed: int = 0) -> dict:
    """``{"iou", "cd", "nc"}`` of a prediction against a reference (cd unscaled)."""
    cd, nc = chamfer_nc(pred, ref, n, seed)
    return {"iou": volume_iou(pred, ref, n, seed), "cd": cd, "nc": nc}


def mask_iou(pred, true) -> float:
    """IoU of two boolean masks of one shape (1.0 when both are empty is not useful here: 0.0)."""
    pred, true = np.asarray(pred, bool), np.asarray(true, bool)
    return float((pred & true).sum() / max((pred | true).sum(), 1))
