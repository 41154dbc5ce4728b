"""Shared fixtures: a tiny dataset in the on-disk format (simple solids, no generator)."""

import pytest
import trimesh

from model.data import build, store


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory):
    """Three simple shapes in the dataset format (boxes and a sphere: no generator needed)."""
    root = tmp_path_factory.mktemp("data")
    meshes = [trimesh.creation.box(extents=(0.5, 0.3, 0.4)), trimesh.creation.icosphere(3, 0.35),
              trimesh.creation.cylinder(0.2, 0.6)]
    for i, m in enumerate(meshes):
        pts, occ, sk, dp, nm = build.process_mesh(m, seed=i)
        store.write_shape(root, f"s{i}", m, pts, occ, sk, dp, nm, {"subtype": "test"})
    store.write_splits(root, {"train": ["s0", "s1", "s2"], "test": ["s0"]})
    store.write_json(root / "meta.json", {"category": "chair", "format": 1})
    return root




@pytest.fixture(autouse=True, scope="session")
def _autosave_in_temp(tmp_path_factory):
    """Keep the app's autosave out of the user's data folder during tests."""
    import os

    d = tmp_path_factory.mktemp("autosave")
    old = os.environ.get("GA_SKETCHING_AUTOSAVE_DIR")
    os.environ["GA_SKETCHING_AUTOSAVE_DIR"] = str(d)
    yield d
    if old is None:
        os.environ.pop("GA_SKETCHING_AUTOSAVE_DIR", None)
    else:
        os.environ["GA_SKETCHING_AUTOSAVE_DIR"] = old
