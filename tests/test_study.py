"""User-study scoring, records and the report (model/study.py, ``ga-sketching study report``)."""

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from model.study import (
    CSV_COLUMNS,
    DEFAULT_TASKS,
    STUDY_JSON,
    StudyError,
    Task,
    check_participant_id,
    load_tasks,
    mark_resumed,
    new_record,
    read_record,
    report,
    resume_point,
    set_questionnaires,
    sus_score,
    task_metrics,
    tlx_workload,
    write_record,
)


def test_sus_known_answers():
    assert sus_score([3] * 10) == 50.0
    assert sus_score([5, 1] * 5) == 100.0  # the best answers: agree with odd, disagree with even items
    assert sus_score([1, 5] * 5) == 0.0
    # worked example: odd items 4,5,4,5,4 give 3+4+3+4+3 = 17; even items 2,1,2,1,2 give 17; 34 x 2.5
    assert sus_score([4, 2, 5, 1, 4, 2, 5, 1, 4, 2]) == 85.0
    assert sus_score([5, 1, 4, 2, 3, 3, 4, 1, 5, 2]) == 80.0
    for bad in ([3] * 9, [3] * 9 + [6], [3] * 9 + [0], [3] * 9 + [2.5], [3] * 9 + [True], None):
        with pytest.raises(StudyError):
            sus_score(bad)


def test_tlx_workload_reverses_performance():
    assert tlx_workload([1, 1, 1, 5, 1, 1]) == 0.0  # no demand, perfect performance
    assert tlx_workload([5, 5, 5, 1, 5, 5]) == 100.0
    assert tlx_workload([3] * 6) == 50.0
    assert tlx_workload([2, 1, 2, 4, 2, 1]) == pytest.approx(100 * (10 / 6 - 1) / 4)
    with pytest.raises(StudyError, match="6 answers"):
        tlx_workload([1, 2, 3])


def test_tasks_ids_and_metrics(tmp_path):
    assert [t.category for t in DEFAULT_TASKS] == ["chair", "airplane"]
    p = tmp_path / "tasks.json"
    p.write_text(json.dumps({"tasks": [{"category": "chair", "prompt": "Warm-up", "practice": True},
                                       "airplane", {"category": "chair", "name": "chair-2"}]}))
    tasks = load_tasks(p)
    assert [t.name for t in tasks] == ["chair", "airplane", "chair-2"] and tasks[0].practice
    assert "airplane" in tasks[1].prompt
    p.write_text(json.dumps({"tasks": [{"category": "chair", "conditions": {"shadow": False, "mirror": True}}]}))
    assert load_tasks(p)[0].conditions == {"shadow": False, "mirror": True}
    for bad, msg in (({"shadow": "no"}, "bad conditions"), ({"colour": True}, "bad conditions"),
                     (["shadow"], "must be an object")):
        p.write_text(json.dumps({"tasks": [{"category": "chair", "conditions": bad}]}))
        with pytest.raises(StudyError, match=msg):
            load_tasks(p)
    for bad, msg in (({"practice": "false"}, '"practice" must be true or false, not "false"'),
                     ({"prompt": None}, '"prompt" must be a text, not null'),
                     ({"name": 3}, '"name" must be a text, not 3')):
        p.write_text(json.dumps({"tasks": [{"category": "chair", **bad}]}))
        with pytest.raises(StudyError, match=msg):
            load_tasks(p)
    p.write_text(json.dumps({"tasks": [{"category": "boat"}]}))
    with pytest.raises(StudyError, match="unknown task category 'boat'"):
        load_tasks(p)
    p.write_text("{not json")
    with pytest.raises(StudyError, match="not valid JSON"):
        load_tasks(p)
    with pytest.raises(StudyError, match="does not exist"):
        load_tasks(tmp_path / "none.json")
    assert check_participant_id(" P1 ") == "P1"
    for bad in ("", "../x", "a b", "p/1"):
        with pytest.raises(StudyError):
            check_participant_id(bad)
    steps = [{"kind": "generate", "view": [30, 15]}, {"kind": "refine", "view": [120, 15]},
             {"kind": "refine", "view": [390, 15]},  # the first view's azimuth again: not a new view
             {"kind": "edit", "view": [120, 15], "mask": "m.png"}, {"kind": "scale", "target_scale": 1.2},
             {"kind": "scale", "target_scale": 1.1, "sketch": "s.png", "view": [200, 30]}, {"kind": "undo"}]
    assert task_metrics(steps) == {"views": 3, "edits": 1, "steps": 7}


def _fake_study(root, answers):
    """Participants with two tasks each (a box and a sphere as final meshes)."""
    for pid, (sus, tlx) in answers.items():
        rec = new_record(pid, DEFAULT_TASKS)
        pdir = root / pid
        pdir.mkdir(parents=True)
        for i, (t, mesh) in enumerate(zip(DEFAULT_TASKS, (trimesh.creation.box(extents=(0.5, 0.6, 0.4)),
                                                          trimesh.creation.icosphere(2, 0.35)))):
            mesh.export(pdir / f"task{i + 1}_{t.name}.ply")
            rec["tasks"].append({"index": i, "name": t.name, "category": t.category, "prompt": t.prompt,
                                 "practice": False, "seconds": 100.0 * (i + 1), "views": 2 + i, "edits": i,
                                 "steps": 4, "session": f"task{i + 1}_{t.name}", "mesh": f"task{i + 1}_{t.name}.ply"})
        if sus is not None:
            set_questionnaires(rec, sus, tlx)
        write_record(root, rec)


def _nonblank(path):
    img = cv2.imread(str(path))
    assert img is not None and img.shape[0] > 100 and img.shape[1] > 100, path
    return img.std() > 10 and (img.min(-1) < 128).mean() > 0.01


def test_report_csv_plots_and_gallery(tmp_path, capsys):
    root = tmp_path / "study"
    _fake_study(root, {"P1": ([5, 1] * 5, [1, 1, 1, 5, 1, 1]), "P2": ([3] * 10, [3] * 6),
                       "P10": ([4, 2, 5, 1, 4, 2, 5, 1, 4, 2], [2, 1, 2, 4, 2, 1]), "P3": (None, None)})
    (root / "notes").mkdir()  # a folder without study.json is not a participant
    from model.cli import main

    out = tmp_path / "report"
    assert main(["study", "report", str(root), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 participants, 8 task rows" in text and "P3 did not complete" in text
    assert "warning: P1 task1_chair: no storyboard (" in text  # (this fake study kept no session files)
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert list(rows[0]) == CSV_COLUMNS and len(rows) == 8
    assert [r["participant"] for r in rows[::2]] == ["P1", "P2", "P3", "P10"]  # natural order
    p1 = rows[0]
    assert (p1["task"], p1["category"], p1["seconds"], p1["views"], p1["edits"]) == ("1", "chair", "100.0", "2", "0")
    assert rows[1]["category"] == "airplane" and rows[1]["seconds"] == "200.0"
    assert float(p1["sus_score"]) == 100.0 and p1["sus_q1"] == "5" and p1["sus_q2"] == "1"
    assert p1["tlx_performance"] == "5" and float(p1["tlx_workload"]) == 0.0
    assert float(rows[2]["sus_score"]) == 50.0 and float(rows[6]["sus_score"]) == 85.0
    assert rows[4]["sus_score"] == "" and rows[4]["completed"] == "0"
    q = {(r["questionnaire"], r["question"]): r for r in csv.DictReader(open(out / "questions.csv"))}
    assert float(q[("sus", "Q1")]["mean"]) == pytest.approx((5 + 3 + 4) / 3)
    assert float(q[("sus", "Q1")]["std"]) == pytest.approx(np.std([5, 3, 4], ddof=1))
    assert q[("tlx", "Q4")]["text"] == "Performance" and q[("tlx", "Q4")]["n"] == "3"
    for name in ("sus.png", "tlx.png", "gallery.png"):
        assert _nonblank(out / name), name
    g = cv2.imread(str(out / "gallery.png"))
    assert g.shape[0] >= 4 * 200 and g.shape[1] >= 2 * 200  # 4 participants x 2 tasks
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sus_mean"] == pytest.approx((100 + 50 + 85) / 3)
    assert summary["mean_seconds_per_category"] == {"chair": 100.0, "airplane": 200.0}
    # error bars as s.e.m. work too; an empty folder is a clear error
    report(root, tmp_path / "r2", error="sem")
    (tmp_path / "empty").mkdir()
    assert main(["study", "report", str(tmp_path / "empty"), "--out", str(tmp_path / "r3")]) == 2
    assert "no usable participant records" in capsys.readouterr().err
    (tmp_path / "empty" / "P9").mkdir()
    (tmp_path / "empty" / "P9" / "study.json").write_text("{broken")
    assert main(["study", "report", str(tmp_path / "empty"), "--out", str(tmp_path / "r3")]) == 2
    err = capsys.readouterr().err
    assert "P9" in err and "not valid JSON" in err  # why the one record there was not used


def test_by_condition_averages_each_measure_per_condition_value(tmp_path):
    from model.study import by_condition

    rows = [{"participant": "P1", "practice": 0, "condition_shadow": 1, "seconds": 100.0, "views": 2, "edits": 1},
            {"participant": "P1", "practice": 0, "condition_shadow": 0, "seconds": 300.0, "views": 4, "edits": 0},
            {"participant": "P2", "practice": 0, "condition_shadow": 1, "seconds": 200.0, "views": 3, "edits": 1},
            {"participant": "P2", "practice": 1, "condition_shadow": 0, "seconds": 999.0, "views": 9, "edits": 9},
            {"participant": "P2", "practice": 0, "condition_shadow": None, "seconds": 50.0, "views": 1, "edits": 0}]
    got = {(r["condition"], r["value"]): r for r in by_condition(rows)}
    assert set(got) == {("shadow", 1), ("shadow", 0)}  # practice and unfixed tasks left out
    on, off = got[("shadow", 1)], got[("shadow", 0)]
    assert (on["tasks"], on["participants"], on["seconds_mean"]) == (2, 2, 150.0)
    assert on["seconds_std"] == pytest.approx(np.std([100, 200], ddof=1)) and on["views_mean"] == 2.5
    assert (off["tasks"], off["seconds_mean"], off["seconds_std"], off["strokes_mean"]) == (1, 300.0, 0.0, None)
    assert by_condition([{k: v for k, v in r.items() if k != "condition_shadow"} for r in rows]) == []
    # the report writes it when a task fixed a condition
    root = tmp_path / "study"
    _fake_study(root, {"P1": ([3] * 10, [3] * 6)})
    rec = json.loads((root / "P1" / STUDY_JSON).read_text())
    rec["tasks"][0]["conditions"] = {"shadow": False}
    (root / "P1" / STUDY_JSON).write_text(json.dumps(rec))
    report(root, tmp_path / "r")
    back = list(csv.DictReader(open(tmp_path / "r" / "by_condition.csv")))
    assert [(r["condition"], r["value"], r["tasks"], r["seconds_mean"]) for r in back] == [("shadow", "0", "1", "100.0")]


def test_record_round_trip(tmp_path):
    rec = new_record("P7", (Task("airplane", "Fly"),))
    assert rec["task_list"][0]["prompt"] == "Fly" and not rec["completed"]
    with pytest.raises(StudyError):
        set_questionnaires(rec, [3] * 10, [3] * 5)
    assert not rec["completed"]
    set_questionnaires(rec, [4] * 10, [2] * 6)
    p = write_record(tmp_path, rec)
    back = json.loads(p.read_text())
    assert back["sus"] == {"answers": [4] * 10, "score": 50.0} and back["completed"]
    assert back["tlx"]["items"] == ["mental", "physical", "temporal", "performance", "effort", "frustration"]


def test_interaction_metrics_count_what_the_log_says():
    from model.study import INTERACTION_KEYS, interaction_metrics

    events = [{"t": 1.0, "kind": "stroke", "tool": "pen", "seconds": 1.5},
              {"t": 2.0, "kind": "stroke", "tool": "bar", "seconds": 0.5},
              {"t": 3.0, "kind": "stroke", "tool": "eraser", "seconds": 0.25},
              {"t": 4.0, "kind": "stroke", "tool": "mask_area", "seconds": 2.0},
              {"t": 5.0, "kind": "undo_stroke"}, {"t": 6.0, "kind": "selection", "op": "move"},
              {"t": 7.0, "kind": "view"}, {"t": 8.0, "kind": "stroke", "tool": "pen", "seconds": float("nan")}]
    m = interaction_metrics(events)
    assert m == {"strokes": 3, "erasures": 1, "mask_strokes": 1, "stroke_undos": 1, "selection_edits": 1,
                 "draw_seconds": 4.25}
    assert set(m) == set(INTERACTION_KEYS) and interaction_metrics([])["strokes"] == 0


def test_an_unfinished_record_says_where_it_goes_on_and_others_say_why_not(tmp_path):
    tasks = (Task("chair", "Warm-up", practice=True), Task("airplane", conditions={"shadow": False}))
    rec = new_record("P3", tasks)
    assert resume_point(rec) == (tasks, 0)
    rec["tasks"].append({"index": 0, "name": "chair"})
    assert resume_point(rec) == (tasks, 1)
    mark_resumed(rec, 1, tasks)
    assert rec["restarted"] == [1] and rec["resumed"][0]["task"] == 1
    rec["tasks"].append({"index": 1, "name": "airplane"})
    assert resume_point(rec) == (tasks, 2)  # only the questionnaires are left
    mark_resumed(rec, 2, tasks)
    assert rec["restarted"] == [1] and [r["task"] for r in rec["resumed"]] == [1, 2]
    p = write_record(tmp_path, rec)
    assert resume_point(read_record(p))[1] == 2
    for change, why in (({"completed": True}, "has completed"), ({"aborted": True}, "was aborted"),
                        ({"task_list": []}, "no task list"), ({"task_list": [{"prompt": "x"}]}, "damaged task list"),
                        ({"task_list": [{"category": "boat"}]}, "unknown task category"),
                        ({"tasks": [{"index": 1}]}, "damaged task entries"),
                        ({"tasks": ["x"]}, "damaged task entries")):
        with pytest.raises(StudyError, match=why):
            resume_point({**rec, **change})
    for text, why in (("{", "cannot be read"), ('{"kind": "x"}', "not a study record"),
                      (json.dumps({**rec, "format": 99}), "study format 99"),
                      (json.dumps({**rec, "tasks": None}), "damaged")):
        p.write_text(text)
        with pytest.raises(StudyError, match=why):
            read_record(p)


def _task_entry(i, **kw):
    return {"index": i, "name": "chair", "category": "chair", "practice": False, "seconds": 100.0, "views": 2,
            "edits": 0, "steps": 3, "session": None, "mesh": None, **kw}


@pytest.mark.parametrize("damage, why", [
    ({"tasks": {"0": _task_entry(0)}}, "tasks"),
    ({"tasks": ["x"]}, "task 1"),
    ({"tasks": [_task_entry(0, seconds="12 min")]}, "seconds"),
    ({"tasks": [_task_entry(0, views="three")]}, "views"),
    ({"tasks": [_task_entry("one")]}, "index"),
    ({"tasks": [_task_entry(0, conditions="shadow")]}, "conditions"),
    ({"sus": {"answers": [3] * 9, "score": 50.0}, "completed": True}, "SUS"),
    ({"tlx": {"answers": [3, 3, 3, 3, 3, 9], "workload": 50.0}, "completed": True}, "NASA-TLX"),
    ({"sus": [3] * 10}, "SUS"),
])
def test_a_hand_edited_record_that_cannot_be_reported_is_skipped_with_a_warning(tmp_path, capsys, damage, why):
    """A study.json edited by hand (a task list turned into an object, a time written as text, nine SUS
    answers): the report stopped with a traceback or numpy's 'inhomogeneous shape' and wrote nothing for the
    others."""
    from model.cli import main

    root = tmp_path / "study"
    good = new_record("P1")
    good["tasks"] = [_task_entry(0)]
    write_record(root, set_questionnaires(good, [3] * 10, [3] * 6))
    bad = new_record("P2")
    bad["tasks"] = [_task_entry(0)]
    bad.update(damage)
    write_record(root, bad)
    assert main(["study", "report", str(root), "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    assert "warning: " in text and "P2" in text and why in text and "skipped" in text
    assert "1 participants, 1 task rows" in text
    rows = list(csv.DictReader(open(tmp_path / "out" / "study.csv")))
    assert [r["participant"] for r in rows] == ["P1"]


def test_answers_whose_score_is_missing_are_scored_by_the_report(tmp_path, capsys):
    """A record whose SUS and TLX answers lack their score and workload (edited or made by hand, null or left
    out): the report stopped with a traceback (KeyError 'score'; TypeError from a null); it scores them."""
    from model.cli import main

    root = tmp_path / "study"
    for pid, gone in (("P1", None), ("P2", "null")):
        r = new_record(pid)
        r["tasks"] = [_task_entry(0)]
        set_questionnaires(r, [4, 2] * 5, [2, 1, 2, 4, 2, 1])
        for key, score in (("sus", "score"), ("tlx", "workload")):
            if gone is None:
                del r[key][score]
            else:
                r[key][score] = None
        write_record(root, r)
    assert main(["study", "report", str(root), "--out", str(tmp_path / "out")]) == 0
    assert "2 participants, 2 task rows" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "out" / "study.csv")))
    assert [(r["sus_score"], r["tlx_workload"]) for r in rows] == [("75.0", str(round(tlx_workload([2, 1, 2, 4, 2, 1]), 4)))] * 2
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["sus_mean"] == 75.0


def test_a_report_stopped_while_it_draws_a_chart_leaves_the_earlier_chart_whole(tmp_path, monkeypatch):
    """sus.png and tlx.png were written by matplotlib straight into place: a report stopped while writing one
    (Ctrl-C, a full disk) left half a PNG where the earlier report's chart was. They are written atomically, as
    every other file of the report."""
    from matplotlib.figure import Figure

    root = tmp_path / "study"
    r = new_record("P1")
    r["tasks"] = [_task_entry(0)]
    write_record(root, set_questionnaires(r, [3] * 10, [3] * 6))
    out = tmp_path / "out"
    report(root, out)
    before = (out / "sus.png").read_bytes()
    real = Figure.savefig

    def cut_off(self, f, **k):  # the chart's first 100 bytes written where it goes, then stopped
        buf = __import__("io").BytesIO()
        real(self, buf, **k)
        if hasattr(f, "write"):
            f.write(buf.getvalue()[:100])
        else:
            Path(f).write_bytes(buf.getvalue()[:100])
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", cut_off)
    with pytest.raises(KeyboardInterrupt):
        report(root, out)
    assert (out / "sus.png").read_bytes() == before
    assert not [f.name for f in out.iterdir() if f.name.endswith(".tmp")]


def test_task_folders_keep_the_letters_of_any_script():
    """A study run in Chinese or Greek: "椅子" and "飞机" both became task folders named only by their number
    (task1_-, task2_-), and the storyboards P1_task1_-.png; the letters stay now, other characters still go."""
    from model.study import task_folder_name

    assert task_folder_name(0, Task("chair", name="椅子")) == "task1_椅子"
    assert task_folder_name(1, Task("airplane", name="αεροπλάνο 2")) == "task2_αεροπλάνο-2"
    assert task_folder_name(2, Task("chair", name="a/b\\c:d*?")) == "task3_a-b-c-d-"
    assert task_folder_name(0, Task("chair", name="free_form-1")) == "task1_free_form-1"


def test_a_participant_who_did_no_task_still_has_a_row(tmp_path, capsys):
    """A participant who aborted during the first task (or whose tasks are all missing) was counted in
    "N participants" but had no row in study.csv at all: the table read as if they never took part."""
    from model.cli import main

    root = tmp_path / "study"
    p1 = new_record("P1")
    p1["tasks"] = [_task_entry(0), _task_entry(1, category="airplane", name="airplane")]
    write_record(root, set_questionnaires(p1, [3] * 10, [3] * 6))
    p2 = new_record("P2")
    p2["aborted"] = True
    write_record(root, p2)
    assert main(["study", "report", str(root), "--out", str(tmp_path / "out")]) == 0
    assert "2 participants" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "out" / "study.csv")))
    assert [(r["participant"], r["task"]) for r in rows] == [("P1", "1"), ("P1", "2"), ("P2", "")]
    assert rows[2]["completed"] == "0" and rows[2]["seconds"] == "" and rows[2]["sus_score"] == ""
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["mean_seconds_per_category"] == {"chair": 100.0, "airplane": 100.0}


def test_participant_ids_that_differ_only_in_case_or_repeat_are_warned_about(tmp_path, capsys):
    """P1 and p1 (two folders on Linux, one on macOS or Windows), or a participant's folder copied as
    P1-backup: the report counted them as separate participants without a word, and the copy's storyboard
    replaced the original's (both named P1_<task>.png)."""
    import shutil

    from model.cli import main

    root = tmp_path / "study"
    for pid in ("P1", "p1", "P2"):
        rec = new_record(pid)
        rec["tasks"] = [_task_entry(0)]
        write_record(root, set_questionnaires(rec, [3] * 10, [3] * 6))
    shutil.copytree(root / "P2", root / "P2-backup")
    assert main(["study", "report", str(root), "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    assert "4 participants" in text
    warn = [line for line in text.splitlines() if line.startswith("warning:") and "same" in line]
    assert len(warn) == 2, text
    assert any("P1" in w and "p1" in w for w in warn) and any("P2-backup" in w for w in warn)


def test_storyboards_of_participants_with_the_same_id_never_replace_each_other(demo, tmp_path, capsys):
    """Storyboards were named <participant>_<session>.png, so the copied folder P2-backup (ID P2)
    replaced P2's, and P1's and p1's were one file on a case-insensitive disk (macOS, Windows): a task's
    storyboard silently lost. Now every name is unique but for case (by folder, then -2), said in a
    warning, and study.csv's storyboard column gives each task's own."""
    import shutil

    from model.cameras import View
    from model.cli import main
    from model.recording import Recorder, engine_settings, weights_identity
    from model.session import Session
    from model.storyboard import LABEL_H

    def session(path, n):  # a session of n steps: a sketch, then n - 1 rescalings
        s = Session("chair", model=demo.model, resolution=32, history=8)
        rec = Recorder("chair", weights_identity(kind="demo"), engine_settings(s))
        rec.generate(s, demo.sketches[0], View(30.0, 15.0))
        for i in range(n - 1):
            rec.set_scale(s, 1.0 + 0.1 * (i + 1))
        if path.exists():
            shutil.rmtree(path)
        rec.save(path)

    root = tmp_path / "study"
    for n, pid in enumerate(("P1", "p1", "P2"), 1):
        rec = new_record(pid)
        rec["tasks"] = [_task_entry(0, session="task1_chair", steps=n)]
        write_record(root, set_questionnaires(rec, [3] * 10, [3] * 6))
        session(root / pid / "task1_chair", n)
    shutil.copytree(root / "P2", root / "P2-backup")  # and the copy went on for a step
    rec = read_record(root / "P2-backup" / STUDY_JSON)
    rec["tasks"][0]["steps"] = 4
    (root / "P2-backup" / STUDY_JSON).write_text(json.dumps(rec))
    session(root / "P2-backup" / "task1_chair", 4)

    out = tmp_path / "out"
    assert main(["study", "report", str(root), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    boards = sorted(p.name for p in (out / "storyboards").iterdir())
    assert boards == sorted(["P1_task1_chair.png", "p1_task1_chair-2.png", "P2_task1_chair.png",
                             "P2-backup_task1_chair.png"]), boards
    assert len({b.casefold() for b in boards}) == 4
    assert "warning: P2 in P2-backup/: storyboards named P2-backup_task1_chair.png" in text
    assert "warning: p1 in p1/: storyboards named p1_task1_chair-2.png" in text
    assert "warning: P1 in P1/" not in text and "warning: P2 in P2/" not in text  # they keep their names
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert sorted(r["storyboard"] for r in rows) == sorted(f"storyboards/{b}" for b in boards)
    head_h, row_h = LABEL_H + 6, LABEL_H + 192 + 4
    for r in rows:  # each row's storyboard is its own session's: as many steps as the row says
        img = cv2.imread(str(out / r["storyboard"]))
        assert img.shape[0] == head_h + int(r["steps"]) * row_h, r
    # the folder column finds each row's session (its path is in the participant's folder, not named by the ID)
    assert sorted(r["folder"] for r in rows) == ["P1", "P2", "P2-backup", "p1"]
    for r in rows:
        assert (root / r["folder"] / r["session"]).exists() and r["storyboard"].startswith(f"storyboards/{r['folder']}_")
