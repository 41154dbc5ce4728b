"""File > Use weights, under Xvfb: a weights bundle is checked in the worker before the session
starts over with it, kept for the next starts, and File > Use the bundled weights goes back; a file
that is not a bundle changes nothing and says why."""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw_chair, generated, key, wait_until  # noqa: E402,F401
from PySide6 import QtCore  # noqa: E402

pytestmark = GUI_MARKS
Qt = QtCore.Qt


def test_use_weights_checks_the_bundle_then_starts_over_with_it(make_window, demo_bundle, tmp_path):
    from app.main_window import build_parser, session_options
    from app.sessions import SessionOptions

    w = make_window(options=SessionOptions(resolution=32, threads=None))
    shape = generated(w)
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a torch file")
    assert w.load_weights(broken, confirm=False)
    assert "Could not use the weights broken.pt" in w.last_error and w.shape is shape  # nothing changed
    assert not w.load_weights(tmp_path / "missing.pt", confirm=False) and "is not a file" in w.last_error
    assert w.prefs.weights() is None
    assert w.load_weights(demo_bundle, confirm=False)
    assert w.engine_state == "ready" and w.shape is None and w.options.weights == str(demo_bundle)
    assert "Using tiny.pt for every category" in w.last_message
    assert dict(w.engine_about)["weights"].startswith("tiny.pt")
    generated(w)  # the bundle's model makes shapes
    assert w.prefs.weights() == str(demo_bundle.resolve())
    o = session_options(build_parser().parse_args([]), w.prefs.engine(), w.prefs.weights())
    assert o.weights == str(demo_bundle.resolve())  # the next start uses it
    o = session_options(build_parser().parse_args(["--random-weights"]), w.prefs.engine(), w.prefs.weights())
    assert o.weights is None and o.random_weights  # the command line wins
    assert w.use_bundled_weights(confirm=False)
    assert w.options.weights is None and w.prefs.weights() is None and w.shape is None
    assert not w.use_bundled_weights(confirm=False) and "bundled weights are in use" in w.last_message
    # a bundle that says what it was trained on: the message names it (it is used for every category)
    from model import weights

    planes = tmp_path / "planes.pt"
    tiny = weights.load_bundle(demo_bundle)
    weights.save_bundle(planes, tiny["state_dict"], tiny["net_config"], {"category": "airplane"})
    assert w.load_weights(planes, confirm=False)
    assert "Using planes.pt (trained on airplane shapes) for every category" in w.last_message, w.last_message


def test_a_bundle_the_session_cannot_use_is_refused_before_anything_changes(make_window, tmp_path):
    """A PIFu baseline's bundle loads as a network but is no GA-Sketching model: refused with the session's
    own reason before the session starts over or the choice is kept for the next starts; a kept choice whose
    file has gone since is said at the start, not dropped silently."""
    from app.sessions import SessionOptions
    from model import weights
    from model.nets import build_model
    from model.nets.config import tiny_config

    cfg = tiny_config().replace(variant="pifu")
    pifu = weights.save_bundle(tmp_path / "pifu.pt", build_model(cfg).state_dict(), cfg.to_dict(), {"category": "chair"})
    w = make_window(options=SessionOptions(resolution=32, threads=None))
    shape = generated(w)
    assert w.load_weights(pifu, confirm=False)
    assert "Could not use the weights pifu.pt" in w.last_error and "GASketch" in w.last_error, w.last_error
    assert w.shape is shape and w.engine_state == "ready" and w.prefs.weights() is None
    gone = tmp_path / "gone.pt"
    w.prefs.set("engine/weights", str(gone))
    w._sync_prefs()
    w2 = make_window(options=SessionOptions(resolution=32, threads=None))
    assert w2.engine_state == "ready"
    assert "gone.pt" in w2.last_message and "bundled weights are in use" in w2.last_message, w2.last_message


def test_a_bundle_moved_or_replaced_after_it_was_loaded_keeps_working_and_is_recorded_as_loaded(make_window,
                                                                                               demo_bundle, tmp_path):
    """File > Use weights' bundle is read once; a file moved away or replaced afterwards (a cleaned-up Downloads
    folder, a newer export over it) did not stop the loaded network: a category switch made generation
    unavailable ("No such file or directory"), and a replaced file was recorded as the weights of steps the old
    network made (a replay then used the wrong weights)."""
    import shutil

    from app.sessions import SessionOptions
    from model import weights
    from model.nets import build_model
    from model.nets.config import tiny_config
    from model.recording import file_sha256

    mine = tmp_path / "mine.pt"
    shutil.copy(demo_bundle, mine)
    loaded = file_sha256(mine)
    w = make_window(session_factory=None, options=SessionOptions(weights=str(mine), resolution=32, threads=None))
    assert w.engine_state == "ready", w.last_message
    generated(w)
    cfg = tiny_config()
    weights.save_bundle(mine, build_model(cfg).state_dict(), cfg.to_dict(), {"note": "another network"})
    assert file_sha256(mine) != loaded
    w.set_engine_preferences({"device": None, "resolution": 128, "threads": 1})  # (new options, same network)
    assert w.switch_category("airplane", confirm=False)
    assert w.engine_state == "ready", w.last_message
    rec = w._wrec.recorder
    assert rec.weights["airplane"]["sha256"] == loaded, rec.weights  # what the running network was loaded from
    mine.unlink()
    assert w.switch_category("chair", confirm=False)
    assert w.engine_state == "ready", w.last_message
    generated(w)  # the loaded network goes on making shapes
    assert rec.weights["chair"]["sha256"] == loaded


def test_a_kept_bundle_that_has_gone_is_said_once_and_not_said_replaced_by_the_bundled_weights_when_others_run(
        make_window, tmp_path):
    """The bundle File > Use weights chose in an earlier run has gone: said at the start, not again at every
    category switch (each toast said it anew), and never said "the bundled weights are in use" where the
    command line runs others (--random-weights)."""
    from app.sessions import SessionOptions

    gone = tmp_path / "gone.pt"
    w = make_window(options=SessionOptions(resolution=32, threads=None))
    w.prefs.set("engine/weights", str(gone))
    w._sync_prefs()
    w2 = make_window(options=SessionOptions(resolution=32, threads=None))
    assert "gone.pt" in w2.last_message and "bundled weights are in use" in w2.last_message, w2.last_message
    assert w2.switch_category("airplane", confirm=False) and w2.engine_state == "ready"
    assert "gone.pt" not in w2.last_message and "Ready" in w2.last_message, w2.last_message
    w3 = make_window(options=SessionOptions(random_weights=True, resolution=32, threads=None))
    assert w3.engine_state == "ready"
    assert "bundled weights are in use" not in w3.last_message, w3.last_message


def test_work_done_while_the_bundle_is_checked_is_not_lost_without_a_question(make_window, demo_bundle, monkeypatch):
    """File > Use weights checks the bundle in the worker (seconds for a large one) while the window stays usable:
    strokes drawn meanwhile were wiped by the start-over without a question (the one asked before the check was
    about the work then, or there was none)."""
    import threading

    import model.weights as mw
    from app.sessions import SessionOptions

    entered, release = threading.Event(), threading.Event()
    real = mw.load_model

    def gated(*a, **k):
        entered.set()
        assert release.wait(20)
        return real(*a, **k)

    monkeypatch.setattr(mw, "load_model", gated)
    w = make_window(options=SessionOptions(resolution=32, threads=None), sync=False)
    assert wait_until(lambda: w.engine_state == "ready", 20)
    asked = []
    w.ask = lambda q: asked.append(q) or False
    assert w.load_weights(demo_bundle)  # nothing to lose yet: not asked
    assert asked == [] and entered.wait(20)
    draw_chair(w)  # while it is checked
    strokes = w.history.current.ink
    release.set()
    assert wait_until(lambda: not w._calls, 20)
    assert len(asked) == 1 and "made while it was checked will be lost" in asked[0], asked
    assert w.history.current.ink == strokes and w.options.weights is None and w.prefs.weights() is None
    assert "tiny.pt was not used; your work is kept" in w.last_message, w.last_message
    w.ask = lambda q: asked.append(q) or True  # yes: the bundle is used
    entered.clear()
    assert w.load_weights(demo_bundle) and entered.wait(20)
    draw_chair(w)
    release.set()
    assert wait_until(lambda: not w._calls and w.engine_state == "ready", 20)
    assert w.options.weights == str(demo_bundle) and w.history.current.is_blank, w.last_message
    # a step asked for while it is checked waits behind the check: the start-over would drop it
    entered.clear()
    release.clear()
    assert w.load_weights(demo_bundle, confirm=False) and entered.wait(20)
    draw_chair(w)
    key(w, Qt.Key.Key_G)
    release.set()
    assert wait_until(lambda: not w._calls and not w.engine.busy, 30)
    assert w.shape is not None and w.shape.n_faces > 0, w.last_message  # the step's shape is shown, not dropped


def test_a_bundle_that_would_run_code_or_is_cut_short_is_refused_without_the_advice_to_load_it_unsafely(
        make_window, demo_bundle, tmp_path):
    """File > Use weights of a pickle that would run code (``os.system`` in it) was refused with torch's own
    paragraph: "Re-running `torch.load` with `weights_only` set to `False` will likely succeed"; a bundle cut short
    (an interrupted download) with miniz's paragraph of advice. Now: one line saying why."""
    import os

    import torch

    from app.sessions import SessionOptions

    class RunsCode:
        def __reduce__(self):
            return (os.system, ("echo this should never run",))

    evil = tmp_path / "evil.pt"
    torch.save({"kind": "ga-sketching-weights", "format": 2, "x": RunsCode()}, evil)
    cut = tmp_path / "cut.pt"
    cut.write_bytes(demo_bundle.read_bytes()[:-100])
    w = make_window(options=SessionOptions(resolution=32, threads=None))
    for p, why in ((evil, "refused by the safe loader (weights_only=True): Trying to load unsupported GLOBAL"),
                   (cut, "(the file is damaged or cut short)")):
        assert w.load_weights(p, confirm=False)
        err = w.last_error
        assert f"Could not use the weights {p.name}" in err and why in err, err
        assert "likely succeed" not in err and "set to `False`" not in err and "If you are seeing" not in err, err
        assert len(err.splitlines()) == 1 and w.prefs.weights() is None


def test_a_bundle_whose_int8_scales_do_not_fit_its_tensors_is_refused_not_loaded_wrong(make_window, demo_bundle,
                                                                                       tmp_path):
    """A damaged (or hand-made) bundle with one scale where a weight matrix needs one per output channel loaded:
    the scale broadcast over every channel and the network ran with wrong weights, without a word."""
    import torch

    from app.sessions import SessionOptions
    from model.weights import WeightsError, load_bundle

    b = torch.load(demo_bundle, weights_only=True)
    name = next(iter(b["quantized"]))
    b["quantized"][name]["scale"] = b["quantized"][name]["scale"][:1]
    bad = tmp_path / "one-scale.pt"
    torch.save(b, bad)
    with pytest.raises(WeightsError, match="one-scale.pt has a corrupt quantized tensor"):
        load_bundle(bad)
    w = make_window(options=SessionOptions(resolution=32, threads=None))
    assert w.load_weights(bad, confirm=False)
    assert "Could not use the weights one-scale.pt" in w.last_error and name in w.last_error, w.last_error
    assert w.options.weights is None
    assert load_bundle(demo_bundle)["n_int8"] == len(b["quantized"])  # a whole bundle loads as before


def test_a_gpu_number_this_machine_does_not_have_is_named_not_blamed_on_the_weights(demo_bundle, monkeypatch):
    """A device such as cuda:1 kept from a machine with two GPUs, on one with a single GPU: torch.load's
    "Attempting to deserialize object on CUDA device 1" came out as "weights file ... is corrupt or not a
    GA-Sketching weights file" (and the app then suggested other weights)."""
    import torch

    from model.weights import WeightsError, load_model

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    with pytest.raises(RuntimeError) as e:
        load_model(demo_bundle, "cuda:1")
    assert not isinstance(e.value, WeightsError) and "corrupt" not in str(e.value)
    assert "'cuda:1' was asked for, but this machine has 1 CUDA device (cuda:0)" in str(e.value), e.value


def test_a_kept_bundle_that_cannot_be_read_at_the_start_says_the_way_back(make_window, demo_bundle, tmp_path):
    """File > Use weights' bundle of an earlier run, damaged since (a copy cut short): the start said only
    "Generation is unavailable: weights file ... is corrupt", not that File > Use the bundled weights goes back."""
    from app.sessions import SessionOptions

    cut = tmp_path / "cut.pt"
    cut.write_bytes(demo_bundle.read_bytes()[:-100])
    w = make_window(session_factory=None, options=SessionOptions(weights=str(cut), resolution=32, threads=None))
    assert w.engine_state == "unavailable"
    assert "cut.pt is corrupt" in w.last_message and "File > Use the bundled weights goes back" in w.last_message
    assert w.use_bundled_weights(confirm=False) and w.options.weights is None


def test_weights_trained_on_another_category_are_said_at_each_start_of_a_session_they_do_not_fit(
        make_window, demo_bundle, tmp_path):
    """File > Use weights' bundle is used for every category: after a switch to a category it was not trained on,
    the window said only "Ready: draw a chair" (the command line says "trained on airplane shapes, not chair:
    expect a poor chair"), and Help > About left the training category out."""
    from app.sessions import SessionOptions
    from model import weights

    tiny = weights.load_bundle(demo_bundle)
    planes = weights.save_bundle(tmp_path / "planes.pt", tiny["state_dict"], tiny["net_config"],
                                 {"category": "airplane"})
    w = make_window(session_factory=None, options=SessionOptions(weights=str(planes), resolution=32, threads=None),
                    category="airplane")
    assert w.engine_state == "ready" and "trained on" not in w.last_message, w.last_message
    assert "trained on" not in dict(w.about_rows())
    assert w.switch_category("chair", confirm=False) and w.engine_state == "ready"
    assert "These weights were trained on airplane shapes, not chair shapes: expect a poor chair" in w.last_message
    assert dict(w.about_rows())["trained on"].startswith("airplane shapes, not chair shapes")


def test_a_bundle_of_a_newer_or_odd_format_says_which_and_what_to_do(make_window, demo_bundle, tmp_path):
    """A bundle whose format is the text "2" was refused as "has weights format 2; this version reads formats 1, 2"
    (a contradiction on its face), one with format True was read as format 1, and a newer format said nothing of
    updating the app."""
    import torch

    from app.sessions import SessionOptions

    b = torch.load(demo_bundle, weights_only=True)
    w = make_window(options=SessionOptions(resolution=32, threads=None))
    for fmt, said in ((3, "has weights format 3; this version reads formats 1, 2 (it was written by a newer "
                          "GA-Sketching: update the app to use it)"),
                      ("2", "has weights format '2'; this version reads formats 1, 2"),
                      (True, "has weights format True")):
        p = tmp_path / "odd.pt"
        torch.save(dict(b, format=fmt), p)
        assert w.load_weights(p, confirm=False)
        assert said in w.last_error and w.options.weights is None, w.last_error
