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


@pytest.fixture(autouse=True)
def _own_preferences(tmp_path, monkeypatch):
    """Every test's windows keep their preferences (app.settings) in a file of the test's own,
    never in the user's."""
    monkeypatch.setenv("GA_SKETCHING_SETTINGS", str(tmp_path / "preferences.ini"))
    return tmp_path / "preferences.ini"


@pytest.fixture(scope="module")
def one_thread():
    """Pin torch to one thread for a module (on a shared CPU one thread is faster, and the GUI
    thread keeps a core); restored afterwards."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="session")
def demo():
    """The engine's demo model, fitted once per test run: a tiny 32^3 network whose decoder is
    fitted to a procedural chair, so its field has a real surface."""
    import torch

    from model.nets.config import tiny_config
    from model.session import fit_demo_model

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return fit_demo_model(tiny_config(grid=32), "chair", shape_seed=3, steps=150, batch=2048, lr=2e-2)
    finally:
        torch.set_num_threads(n)


@pytest.fixture(scope="module")
def factory(demo):
    """A session factory for app windows, on the demo model."""
    from model.session import Session

    return lambda category: Session(category, model=demo.model, resolution=32, history=8)


@pytest.fixture
def make_window(qtbot, factory, tmp_path):
    """Make shown, active main windows (sync engine, no dialogs, no shadows, autosave in tmp)."""
    from PySide6.QtTest import QTest

    from app.main_window import MainWindow

    made = []

    def make(**kw):
        kw.setdefault("session_factory", factory)
        kw.setdefault("sync", True)
        kw.setdefault("dialogs", False)
        kw.setdefault("shadows_root", tmp_path / "no-shadows")
        kw.setdefault("autosave_dir", tmp_path / "autosave")
        w = MainWindow(**kw)
        qtbot.addWidget(w)
        w.resize(1200, 720)
        w.show()
        w.activateWindow()
        assert QTest.qWaitForWindowExposed(w) and QTest.qWaitForWindowActive(w)  # shortcuts need it
        made.append(w)
        return w

    yield make
    for w in made:
        w.close()


@pytest.fixture(scope="session")
def demo_bundle(demo, tmp_path_factory):
    """The demo model saved as a weights bundle (int8 kernels, fp16 rest), for CLI and replay tests."""
    from model import weights

    p = tmp_path_factory.mktemp("weights") / "tiny.pt"
    weights.save_bundle(p, demo.model.state_dict(), demo.model.cfg.to_dict(), {"note": "test demo model"})
    return p


@pytest.fixture(scope="session")
def completion_demo(demo):
    """The demo model as a point-cloud completion model (``lift_extra_channels = 1``): its weights
    copied by ``transfer_weights`` (the new channel zero), then that channel of the lifting's first
    conv set to seeded random values, so that a cloud changes the shape."""
    import torch

    from model.nets import GASketch, transfer_weights

    model = GASketch(demo.model.cfg.replace(lift_extra_channels=1))
    transfer_weights(model, demo.model.state_dict())
    g = torch.Generator().manual_seed(0)
    w = model.lifting.conv_0.weight
    with torch.no_grad():
        w[:, 3:] = torch.randn(w[:, 3:].shape, generator=g) * float(w[:, :3].std())
    return model.eval()


@pytest.fixture(scope="session")
def completion_bundle(completion_demo, tmp_path_factory):
    """The completion demo model saved as a weights bundle."""
    from model import weights

    p = tmp_path_factory.mktemp("weights") / "tiny-completion.pt"
    weights.save_bundle(p, completion_demo.state_dict(), completion_demo.cfg.to_dict(), {"note": "test completion"})
    return p
