"""Edit > Preferences, under Xvfb: the engine's device, mesh resolution and threads are chosen in a
dialog, kept between runs, given to the next start's engine (the command line winning), the threads
set at once; bad values are their defaults; a device that is not there says where to change it."""

import pytest

pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from app_support import GUI_MARKS, demo_one_thread, draw_chair, generated, key  # noqa: E402,F401
from PySide6 import QtCore, QtWidgets  # noqa: E402

pytestmark = GUI_MARKS


def test_the_dialog_offers_the_cpu_and_the_gpus_torch_sees(make_window):
    from app.preferences import PreferencesDialog

    w = make_window()
    defaults = w.prefs.engine()
    assert defaults == {"device": None, "resolution": 128, "threads": -1}
    dlg = PreferencesDialog(defaults, [], "cpu, fp32, 1 torch thread", w)
    assert dlg.engine() == defaults and not dlg.threads.isEnabled()
    assert any("sees no CUDA GPU" in lb.text() for lb in dlg.findChildren(QtWidgets.QLabel))
    dlg = PreferencesDialog(defaults, [("cuda:0", "cuda:0: Some GPU")], parent=w)
    assert not any("sees no CUDA GPU" in lb.text() for lb in dlg.findChildren(QtWidgets.QLabel))
    dlg.device.setCurrentIndex(dlg.device.findData("cuda:0"))
    dlg.resolution.setCurrentIndex(dlg.resolution.findData(256))
    dlg.auto_threads.setChecked(False)
    dlg.threads.setValue(1)
    assert dlg.threads.isEnabled() and dlg.engine() == {"device": "cuda:0", "resolution": 256, "threads": 1}
    # a GPU chosen on another machine is kept, and said not to be here
    back = PreferencesDialog({"device": "cuda:3", "resolution": 64, "threads": 2}, [], parent=w)
    assert "not found here" in back.device.currentText() and back.engine()["device"] == "cuda:3"
    assert "cuda:3 is not found here: with it chosen the engine does not start" in back.device_note.text()
    back.device.setCurrentIndex(back.device.findData("auto"))
    assert back.device_note.text() == "This torch build sees no CUDA GPU: the engine runs on the CPU."
    gpu = PreferencesDialog({"device": "cuda:1", "resolution": 64, "threads": 2}, [("cuda:0", "cuda:0: A GPU")],
                            parent=w)
    assert "cuda:1 is not found here" in gpu.device_note.text()
    gpu.device.setCurrentIndex(gpu.device.findData("cuda:0"))
    assert gpu.device_note.text() == "" and gpu.device_note.isHidden()


def test_choices_are_kept_used_at_the_next_start_and_threads_at_once(make_window, _own_preferences):
    import torch

    from app.main_window import build_parser, session_options

    w = make_window()
    w.set_engine_preferences({"device": "auto", "resolution": 64, "threads": -1})
    assert "device and mesh resolution will be used from the next start" in w.last_message
    assert torch.get_num_threads() == 1  # threads unchanged: not set
    w.set_engine_preferences({"device": "auto", "resolution": 64, "threads": 2})
    assert torch.get_num_threads() == 2 and "uses 2 torch threads now" in w.last_message
    assert "2 torch threads" in dict(w.engine_about)["device"]
    w.set_engine_preferences({"device": "auto", "resolution": 64, "threads": 1})
    assert torch.get_num_threads() == 1
    w.close()
    w2 = make_window()
    pref = w2.prefs.engine()
    assert pref == {"device": "auto", "resolution": 64, "threads": 1}
    o = session_options(build_parser().parse_args([]), pref)
    assert (o.device, o.resolution, o.threads) == ("auto", 64, 1)
    o = session_options(build_parser().parse_args(["--device", "cpu", "--resolution", "256", "--threads", "0"]), pref)
    assert (o.device, o.resolution, o.threads) == ("cpu", 256, None)  # the command line wins
    o = session_options(build_parser().parse_args([]), {"device": None, "resolution": 128, "threads": -1})
    assert (o.device, o.resolution, o.threads) == (None, 128, -1)  # the defaults as before
    # a hand-edited file: unreadable values are their defaults
    _own_preferences.write_text("[engine]\ndevice=gpu please\nresolution=100\nthreads=abc\n")
    w3 = make_window()
    assert w3.prefs.engine() == {"device": None, "resolution": 128, "threads": -1}


def test_a_choice_back_to_what_the_app_runs_with_is_not_said_to_wait_for_the_next_start(make_window):
    """Mesh resolution 256 for the next start, then, in a later Preferences, back to the 128 the app started
    with, said '... will be used from the next start of the app' (compared with the last preference, not with
    the running engine); so did the device. Now it says that is the one in use."""
    from app.sessions import SessionOptions

    w = make_window()  # started with the defaults: the default device, 128
    assert w.prefs.engine() == {"device": None, "resolution": 128, "threads": -1}
    w.set_engine_preferences({"device": None, "resolution": 256, "threads": -1})
    assert w.last_message == "The new mesh resolution will be used from the next start of the app."
    w.set_engine_preferences({"device": None, "resolution": 128, "threads": -1})
    assert w.last_message == "The mesh resolution is the one in use now (128)."
    w.set_engine_preferences({"device": "auto", "resolution": 64, "threads": -1})
    assert w.last_message == "The new device and mesh resolution will be used from the next start of the app."
    w.set_engine_preferences({"device": None, "resolution": 64, "threads": -1})  # the device back, 64 kept
    assert w.last_message == "The device is the one in use now (the default)."
    w.set_engine_preferences({"device": "auto", "resolution": 128, "threads": -1})
    assert w.last_message == ("The new device will be used from the next start of the app. The mesh resolution "
                              "is the one in use now (128).")
    assert w.prefs.engine() == {"device": "auto", "resolution": 128, "threads": -1}  # kept all the same
    # started from the command line (--device CPU --resolution 256): those are the ones in use
    w2 = make_window(options=SessionOptions(device="CPU", resolution=256))
    w2.set_engine_preferences({"device": "cpu", "resolution": 256, "threads": -1})
    assert w2.last_message == ("The device is the one in use now (cpu). The mesh resolution is the one in use "
                               "now (256).")
    w2.set_engine_preferences({"device": "cpu", "resolution": 64, "threads": -1})
    assert w2.last_message == "The new mesh resolution will be used from the next start of the app."


def test_a_device_that_is_not_there_says_where_to_choose_another(make_window):
    def factory(category):
        raise RuntimeError("device 'cuda' was asked for, but this torch build sees no CUDA device")

    w = make_window(session_factory=factory)
    assert w.engine_state == "unavailable"
    assert "sees no CUDA device" in w.engine_error and "Edit > Preferences" in w.engine_error
    assert w.act_preferences.isEnabled()


def test_a_command_line_resolution_below_4_or_negative_threads_are_refused_by_the_parser(capsys):
    """``--resolution 0`` used the saved preference without a word (``args.resolution or pref``): the parser refuses
    it, and anything else below 4 or not a number, saying why; a resolution given is used as is."""
    from app.main_window import build_parser, session_options

    for bad in ("0", "-64", "3", "abc"):
        with pytest.raises(SystemExit) as e:
            build_parser().parse_args(["--resolution", bad])
        assert e.value.code == 2
        assert f"--resolution: must be a whole number of at least 4 (e.g. 64, 128 or 256), not '{bad}'" in \
            capsys.readouterr().err
    for bad in ("-1", "two"):
        with pytest.raises(SystemExit):
            build_parser().parse_args(["--threads", bad])
        assert f"--threads: must be a whole number of at least 0 (0: torch's default), not '{bad}'" in \
            capsys.readouterr().err
    assert build_parser().parse_args(["--threads", "0"]).threads == 0
    pref = {"device": None, "resolution": 64, "threads": -1}
    assert session_options(build_parser().parse_args(["--resolution", "4"]), pref).resolution == 4
    assert session_options(build_parser().parse_args([]), pref).resolution == 64


def test_threads_set_in_preferences_last_past_a_category_switch_and_new_weights(make_window, demo_bundle):
    """Edit > Preferences sets the torch threads at once; the next session made (a category switch, an opened
    session, File > Use weights) set them back to the count the app started with, while the dialog had said
    "The engine uses 1 torch thread now"."""
    import torch

    from app.sessions import SessionOptions

    w = make_window(session_factory=None, options=SessionOptions(weights=str(demo_bundle), resolution=32, threads=2))
    assert w.engine_state == "ready" and torch.get_num_threads() == 2, w.last_message
    w.set_engine_preferences({"device": None, "resolution": 128, "threads": 1})
    assert torch.get_num_threads() == 1 and "uses 1 torch thread now" in w.last_message
    assert w.switch_category("airplane", confirm=False) and w.engine_state == "ready", w.last_message
    assert torch.get_num_threads() == 1
    assert "1 torch thread" in dict(w.engine_about)["device"]
    assert w.use_bundled_weights(confirm=False) is True
    assert w.load_weights(demo_bundle, confirm=False) and w.engine_state == "ready", w.last_message
    assert torch.get_num_threads() == 1


def test_choices_that_cannot_be_kept_are_not_said_to_be_used_at_the_next_start(make_window, demo_bundle, tmp_path):
    """A preferences file that cannot be written (its folder is a file here; a read-only home elsewhere): Edit >
    Preferences said "The new device will be used from the next start of the app" and File > Use weights that
    the bundle is used "for every category", right over the one warning that nothing is kept."""
    from app.sessions import SessionOptions

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the preferences' folder would be")
    w = make_window(settings=blocker / "preferences.ini", options=SessionOptions(resolution=32, threads=None))
    w.set_engine_preferences({"device": "auto", "resolution": 64, "threads": -1})
    assert w.prefs.sync() is not None  # this file cannot be written
    assert "will be used from the next start" not in w.last_message, w.last_message
    assert "cannot be kept for the next start" in w.last_message and "--device and --resolution" in w.last_message
    assert w.load_weights(demo_bundle, confirm=False) and w.options.weights == str(demo_bundle)
    assert "It is used in this run only" in w.last_message and "--weights" in w.last_message, w.last_message


def test_an_engine_that_cannot_start_for_its_device_does_not_suggest_other_weights(make_window):
    """A kept GPU that is not here (or a refused resolution) left the engine unavailable, and the Generate button's
    and status bar's tooltip said "Start the app with --weights PATH (a trained bundle) or --random-weights":
    no weights would help. Missing weights still suggest them."""
    from model.weights import WeightsError

    def no_gpu(category):
        raise RuntimeError("device 'cuda' was asked for, but this torch build sees no CUDA device")

    w = make_window(session_factory=no_gpu)
    assert w.engine_state == "unavailable"
    for tip in (w.act_generate.toolTip(), w.engine_label.toolTip()):
        assert "sees no CUDA device" in tip and "Edit > Preferences" in tip and "--weights" not in tip, tip

    def no_weights(category):
        raise WeightsError(f"weights file {category}.pt does not exist")

    w2 = make_window(session_factory=no_weights)
    assert "--weights PATH" in w2.act_generate.toolTip(), w2.act_generate.toolTip()


@pytest.mark.parametrize("error", [
    "CUDA out of memory. Tried to allocate 2.00 GiB. GPU 0 has a total capacity of 79.19 GiB of which 1.06 GiB is "
    "free. Including non-PyTorch memory, this process has 78.12 GiB memory in use.\\nIf reserved but unallocated "
    "memory is large try setting PYTORCH_CUDA_ALLOC_CONF=expandable_segments:True to avoid fragmentation.",
    "[enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: can't allocate memory: you tried to allocate "
    "2147483648 bytes. Error code 12 (Cannot allocate memory)"])
def test_a_step_that_runs_out_of_memory_says_so_in_one_line_and_what_may_help(make_window, factory, error):
    """A step that ran out of memory (a 256³ mesh resolution on a small GPU or a full machine) said torch's own
    text: a paragraph of allocator advice (PYTORCH_CUDA_ALLOC_CONF...) or "[enforce fail at alloc_cpu.cpp:127]
    err == 0"; now one line: what ran out, that the shape is as it was, and what may help."""
    import torch

    class RunsOut:
        def __init__(self, session):
            self._s = session
            self.fail = False

        def generate(self, *a, **k):
            if self.fail:
                raise (torch.OutOfMemoryError if "CUDA" in error else RuntimeError)(error)
            return self._s.generate(*a, **k)

        def __getattr__(self, name):
            return getattr(self._s, name)

    made = []
    w = make_window(session_factory=lambda c: made.append(RunsOut(factory(c))) or made[-1])
    shape = generated(w)
    made[-1].fail = True
    draw_chair(w)
    key(w, QtCore.Qt.Key.Key_G)
    err = w.last_error
    where = "the GPU" if "CUDA" in error else "this computer"
    assert err.startswith(f"Generation failed: {where} ran out of memory (the step needed 2.00 GiB more)"), err
    assert "the shape is as it was" in err and "Edit > Preferences" in err and "\n" not in err, err
    assert "PYTORCH_CUDA_ALLOC_CONF" not in err and "enforce fail" not in err
    assert w.shape is shape


def test_an_engine_that_did_not_start_on_its_device_starts_when_another_is_chosen(make_window, demo_bundle):
    """A GPU kept in the preferences is not here: generation is unavailable. Choosing the CPU in Edit > Preferences
    said "The new device will be used from the next start of the app": the app had to be closed and opened again.
    There is no session to keep, so the engine starts now, and the drawing stays."""
    from app.sessions import SessionOptions

    w = make_window(session_factory=None, options=SessionOptions(weights=str(demo_bundle), device="cuda:0",
                                                                 resolution=32, threads=None))
    assert w.engine_state == "unavailable" and "CUDA" in w.engine_error, w.engine_error
    assert "choose another device in Edit > Preferences: the engine then starts at once" in w.last_message
    draw_chair(w)
    strokes = w.history.current.ink
    w.set_engine_preferences({"device": "cpu", "resolution": 64, "threads": -1})
    assert w.engine_state == "ready", w.last_message
    assert w.history.current.ink == strokes and w.options.device == "cpu" and w.options.resolution == 64
    assert w.prefs.engine()["device"] == "cpu"  # kept for the next starts as well
    generated(w)


def test_a_job_that_fails_with_a_bug_logs_its_traceback_and_a_bad_input_does_not(caplog):
    """An engine job that failed for a bug (an IndexError) showed the user "IndexError: list index out of range" and
    logged its traceback at debug level only, so that even ``-v`` gave a bug report nothing to go on."""
    import logging

    from app.engine import Engine

    e = Engine(sync=True)
    got = []
    e.replied.connect(got.append)

    def bug(holder):
        return [][1]

    def bad_input(holder):
        raise ValueError("the sketch is empty")

    with caplog.at_level(logging.INFO, logger="app.engine"):
        e.submit("generate", bug, channel="shape")
        e.submit("generate", bad_input, channel="shape")
    assert [r.error for r in got] == ["IndexError: list index out of range", "the sketch is empty"]
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and "Traceback" in errors[0].getMessage() and ", in bug" in errors[0].getMessage()
    e.shutdown()
