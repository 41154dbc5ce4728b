"""User studies (paper Sec. 5.4): tasks, questionnaires, scoring, per-participant records, reports.

The app's study mode (``app/study.py``) runs the protocol: a participant ID, then each task of
the task list in turn (default: a chair, then an airplane), timed from the moment the task begins
to the participant's "Done", then the SUS and NASA-TLX questionnaires. Everything lands under a
study folder, one sub-folder per participant::

    DIR/<participant>/study.json        the record (below), rewritten after every task
    DIR/<participant>/task1_chair/      the task's session file (``model.recording``)
    DIR/<participant>/task1_chair.ply   the final mesh of the task (absent when there was none)

``study.json``::

    {"kind": "ga-sketching-study", "format": 1, "participant": "P1", "app_version": "0.1.0",
     "created": "...", "modified": "...", "completed": true,
     "tasks": [{"index": 0, "name": "chair", "category": "chair", "prompt": "...", "practice": false,
                "started": "...", "finished": "...", "seconds": 312.4, "views": 3, "edits": 1,
                "steps": 7, "session": "task1_chair", "mesh": "task1_chair.ply"}, ...],
     "sus": {"answers": [4, 2, 5, 1, 4, 2, 5, 1, 4, 2], "score": 85.0},
     "tlx": {"answers": [2, 1, 2, 4, 2, 1], "workload": 16.6667}}

A study that stopped mid-way (the app crashed: neither ``completed`` nor ``aborted``) goes on under the
same ID (``resume_point``, ``mark_resumed``): at its first task not done, with its ``task_list``; the
record then has ``"resumed": [{"at", "task", "app_version"}, ...]`` and ``"restarted": [index, ...]``
(the tasks that were running and started again, whose entries get ``"restarted": true``).

Scoring:

* SUS (Brooke 1996): ten statements, 1 = strongly disagree ... 5 = strongly agree. Odd items
  contribute ``score - 1``, even items ``5 - score``; the sum times 2.5 is the SUS score, 0..100.
* NASA-TLX on the paper's 5-point scale: six items (Mental, Physical, Temporal Demand,
  Performance, Effort, Frustration), each 1..5. As in the paper's Fig. 12, Performance is asked
  as "how successful were you" (1 = failure, 5 = perfect), so a high Performance is good and low
  values are good for the other five. ``workload`` is the unweighted ("raw") TLX on 0..100: the
  mean of the six workloads, Performance reversed (``6 - score``), mapped from 1..5 to 0..100.

Task metrics (``task_metrics``, from the task's recorded steps): ``views`` = distinct views of
the sketch steps (generate, refine, edit, and scale steps that carried a sketch), ``edits`` =
masked edit steps, ``steps`` = every recorded shape step. Interaction metrics
(``interaction_metrics``, from the session's interaction log, ``model.recording``): ``strokes``
(pen, line, bar), ``erasures`` (eraser strokes), ``mask_strokes``, ``stroke_undos``,
``selection_edits`` (moves, copies, ... of a selected part), ``draw_seconds`` (the strokes' press
to release, summed); files from before the log leave them empty.

The task list is configurable by a JSON file (``load_tasks``)::

    {"tasks": [{"category": "chair", "prompt": "Model a chair of your choice."},
               {"category": "airplane", "prompt": "...", "name": "airplane-free"},
               {"category": "chair", "prompt": "Warm-up", "practice": true},
               {"category": "chair", "name": "chair-no-shadow", "conditions": {"shadow": false, "mirror": false}}]}

A task's ``conditions`` (``CONDITIONS``) fix parts of the interface for that task, to compare
conditions within a study (e.g. with and without the shadow); study.json records them with each
task and study.csv has a ``condition_<name>`` column each (1, 0, or empty where not fixed); the
report's ``by_condition.csv`` has, per condition and value, the mean and s.d. of each task measure
(``by_condition``).

Practice tasks are recorded like the others and reported with ``practice = 1``; they are left out
of the gallery. Nothing here imports Qt; plots use matplotlib's Agg canvas (no GUI backend).
"""

from __future__ import annotations

import csv
import json
import logging
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .data.store import atomic_write_bytes
from .shapes import CATEGORIES

log = logging.getLogger(__name__)

KIND = "ga-sketching-study"
FORMAT_VERSION = 1
STUDY_JSON = "study.json"
SCALE = (1, 5)
"""Answers are integers on this 5-point scale."""

SUS_ITEMS = (
    "I think that I would like to use this system frequently.",
    "I found the system unnecessarily complex.",
    "I thought the system was easy to use.",
    "I think that I would need the support of a technical person to be able to use this system.",
    "I found the various functions in this system were well integrated.",
    "I thought there was too much inconsistency in this system.",
    "I would imagine that most people would learn to use this system very quickly.",
    "I found the system very cumbersome to use.",
    "I felt very confident using the system.",
    "I needed to learn a lot of things before I could get going with this system.",
)
SUS_ANCHORS = ("Strongly disagree", "Strongly agree")


@dataclass(frozen=True)
class TlxItem:
    key: str
    title: str
    question: str
    low: str
    high: str


TLX_ITEMS = (
    TlxItem("mental", "Mental Demand", "How mentally demanding was the task?", "Very low", "Very high"),
    TlxItem("physical", "Physical Demand", "How physically demanding was the task?", "Very low", "Very high"),
    TlxItem("temporal", "Temporal Demand", "How hurried or rushed was the pace of the task?", "Very low", "Very high"),
    TlxItem("performance", "Performance", "How successful were you in accomplishing what you were asked to do?",
            "Failure", "Perfect"),
    TlxItem("effort", "Effort", "How hard did you have to work to accomplish your level of performance?",
            "Very low", "Very high"),
    TlxItem("frustration", "Frustration", "How insecure, discouraged, irritated, stressed and annoyed were you?",
            "Very low", "Very high"),
)
TLX_KEYS = tuple(t.key for t in TLX_ITEMS)


class StudyError(ValueError):
    """A bad task list, participant ID, answer set or study record."""


# ----------------------------------------------------------------------------------------------
# scoring
# ----------------------------------------------------------------------------------------------


def check_answers(answers, n: int, name: str) -> list[int]:
    """``n`` integer answers on the 5-point scale, or a ``StudyError``."""
    try:
        a = list(answers)
    except TypeError as e:
        raise StudyError(f"{name}: expected {n} answers, got {answers!r}") from e
    if len(a) != n:
        raise StudyError(f"{name}: expected {n} answers, got {len(a)}")
    out = []
    for i, v in enumerate(a, 1):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not SCALE[0] <= int(v) <= SCALE[1]:
            raise StudyError(f"{name} Q{i}: answers are integers {SCALE[0]}..{SCALE[1]}, got {v!r}")
        out.append(int(v))
    return out


def sus_score(answers) -> float:
    """The System Usability Scale score (0..100) of ten answers 1..5: odd items give
    ``score - 1``, even items ``5 - score``, and the sum is multiplied by 2.5."""
    a = check_answers(answers, 10, "SUS")
    total = sum((v - 1) if i % 2 == 0 else (5 - v) for i, v in enumerate(a))  # i = 0 is item 1 (odd)
    return total * 2.5


def tlx_workload(answers) -> float:
    """Raw (unweighted) NASA-TLX workload on 0..100 from the six 5-point answers (Performance,
    item 4, reversed: a high performance is a low workload)."""
    a = check_answers(answers, 6, "NASA-TLX")
    load = [6 - v if TLX_KEYS[i] == "performance" else v for i, v in enumerate(a)]
    return (float(np.mean(load)) - 1.0) / 4.0 * 100.0


# ----------------------------------------------------------------------------------------------
# tasks
# ----------------------------------------------------------------------------------------------


CONDITIONS = ("shadow", "points", "hints", "mirror", "photo")
"""What a task may fix for its duration (``Task.conditions``, each a boolean; a condition left out is
the app's usual behaviour, which the participant may change): ``shadow``, ``points``, ``hints``: the
canvas's shadow backdrop, spatial-cue points and hints shown or hidden, their toggles locked;
``mirror``: the task's session starts with Mirror symmetry on or off, locked; ``photo``: False
takes reference photos (File > Load reference photo) away for the task."""


@dataclass(frozen=True)
class Task:
    category: str
    prompt: str = ""
    name: str = ""
    practice: bool = False
    conditions: dict = field(default_factory=dict, hash=False)
    """``{condition: bool}`` for conditions of ``CONDITIONS`` (a study's between-task conditions,
    e.g. with and without the shadow)."""

    def __post_init__(self):
        if self.category not in CATEGORIES:
            raise StudyError(f"unknown task category {self.category!r} (use one of {', '.join(CATEGORIES)})")
        bad = [k for k, v in dict(self.conditions).items() if k not in CONDITIONS or not isinstance(v, bool)]
        if bad:
            raise StudyError(f"task {self.name or self.category!r} has bad conditions {sorted(bad)} (each of "
                             f"{', '.join(CONDITIONS)} may be true or false)")
        object.__setattr__(self, "conditions", dict(self.conditions))
        if not self.name:
            object.__setattr__(self, "name", self.category)
        if not self.prompt:
            article = "an" if self.category[0] in "aeiou" else "a"
            object.__setattr__(self, "prompt", f"Model {article} {self.category} of your choice. Press Done when "
                                               "you are happy with it.")


DEFAULT_TASKS = (Task("chair"), Task("airplane"))


def load_tasks(path) -> tuple[Task, ...]:
    """The task list of a JSON file (see the module docstring), or a ``StudyError``."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError as e:
        raise StudyError(f"task list {p} does not exist") from e
    except (OSError, ValueError) as e:
        raise StudyError(f"task list {p} is not valid JSON: {e}") from e
    items = d.get("tasks") if isinstance(d, dict) else d
    if not isinstance(items, list) or not items:
        raise StudyError(f"task list {p} needs a non-empty \"tasks\" list")
    out = []
    for i, t in enumerate(items):
        if isinstance(t, str):
            t = {"category": t}
        if not isinstance(t, dict) or "category" not in t:
            raise StudyError(f"task {i + 1} of {p} needs a \"category\"")
        unknown = set(t) - {"category", "prompt", "name", "practice", "conditions"}
        if unknown:
            raise StudyError(f"task {i + 1} of {p} has unknown keys {sorted(unknown)}")
        cond = t.get("conditions") or {}
        if not isinstance(cond, dict):
            raise StudyError(f"task {i + 1} of {p}: \"conditions\" must be an object, e.g. {{\"shadow\": false}}")
        for key in ("prompt", "name"):
            if key in t and not isinstance(t[key], str):
                raise StudyError(f"task {i + 1} of {p}: \"{key}\" must be a text, not {json.dumps(t[key])}")
        if "practice" in t and not isinstance(t["practice"], bool):
            raise StudyError(f"task {i + 1} of {p}: \"practice\" must be true or false, not {json.dumps(t['practice'])}")
        out.append(Task(str(t["category"]), t.get("prompt", ""), t.get("name", ""), t.get("practice", False), cond))
    return tuple(out)


def task_metrics(steps: list[dict]) -> dict:
    """``{"views", "edits", "steps"}`` of a task's recorded steps (see the module docstring)."""
    views = set()
    edits = 0
    shape_steps = 0
    for s in steps:
        k = s.get("kind")
        if k in ("generate", "refine", "edit") or (k == "scale" and s.get("sketch")):
            v = s.get("view")
            if v is not None:
                views.add((round(float(v[0]) % 360.0, 3), round(float(v[1]), 3)))
        if k == "edit":
            edits += 1
        if k not in ("category",):
            shape_steps += 1
    return {"views": len(views), "edits": edits, "steps": shape_steps}


INTERACTION_KEYS = ("strokes", "erasures", "mask_strokes", "stroke_undos", "selection_edits", "draw_seconds")


def interaction_metrics(events: list[dict]) -> dict:
    """``{"strokes", "erasures", "mask_strokes", "stroke_undos", "selection_edits", "draw_seconds"}``
    of a task's interaction log (``Recorder.events``, see the module docstring)."""
    out = dict.fromkeys(INTERACTION_KEYS, 0)
    out["draw_seconds"] = 0.0
    for e in events:
        k = e.get("kind")
        if k == "stroke":
            tool = e.get("tool")
            key = ("erasures" if tool == "eraser" else "mask_strokes" if "mask" in str(tool) else "strokes")
            out[key] += 1
            sec = e.get("seconds")
            if isinstance(sec, (int, float)) and math.isfinite(sec) and sec >= 0:
                out["draw_seconds"] += float(sec)
        elif k == "undo_stroke":
            out["stroke_undos"] += 1
        elif k == "selection":
            out["selection_edits"] += 1
    out["draw_seconds"] = round(out["draw_seconds"], 3)
    return out


def task_folder_name(index: int, task: Task) -> str:
    """``task<n>_<name>``: the name's letters and digits, any script's (a task named "椅子" was ``task1_-``), and
    ``_``; every other run of characters a ``-``."""
    name = re.sub(r"[^\w-]+", "-", task.name)
    return f"task{index + 1}_{name}"


# ----------------------------------------------------------------------------------------------
# records
# ----------------------------------------------------------------------------------------------

_PID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,39}$")


def check_participant_id(pid: str) -> str:
    pid = (pid or "").strip()
    if not _PID.match(pid):
        raise StudyError("a participant ID is 1-40 letters, digits, '-' or '_' (e.g. P1), starting with a "
                         f"letter or digit; got {pid!r}")
    return pid


def case_twin(root, pid: str) -> str | None:
    """The participant folder under ``root`` (one with a ``study.json``) whose ID is ``pid`` but for case (``p1``
    for ``P1``), or None: on macOS and Windows the two are one folder, and elsewhere a mistyped ID would start a new
    study beside the participant meant (one whose study stopped mid-way goes on only under its own ID)."""
    root = Path(root)
    if not root.is_dir():
        return None
    for d in sorted(root.iterdir()):
        if d.name != pid and d.name.casefold() == pid.casefold() and (d / STUDY_JSON).is_file():
            return d.name
    return None


def new_record(participant: str, tasks=DEFAULT_TASKS) -> dict:
    from .recording import app_version, utc_now

    now = utc_now()
    return {"kind": KIND, "format": FORMAT_VERSION, "participant": check_participant_id(participant),
            "app_version": app_version(), "created": now, "modified": now, "completed": False,
            "task_list": [asdict(t) for t in tasks], "tasks": [], "sus": None, "tlx": None}


def read_record(path) -> dict:
    """The study record at ``path`` (a participant's ``study.json``), or a ``StudyError`` that says why it
    cannot be read."""
    p = Path(path)
    try:
        r = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise StudyError(f"{p} cannot be read ({e})") from e
    if not isinstance(r, dict) or r.get("kind") != KIND:
        raise StudyError(f"{p} is not a study record")
    if not isinstance(r.get("format"), int) or r["format"] > FORMAT_VERSION:
        raise StudyError(f"{p} has study format {r.get('format')!r}; this version reads {FORMAT_VERSION}")
    if not isinstance(r.get("tasks"), list) or not isinstance(r.get("participant"), str):
        raise StudyError(f"{p} is damaged (no task entries or participant)")
    return r


def resume_point(record: dict) -> tuple[tuple[Task, ...], int]:
    """Where an unfinished study goes on after the app stopped mid-way (a crash, a power cut): the
    record's own task list and the index of its first task not done (``len(tasks)``: only the
    questionnaires are left). A ``StudyError`` says why a record cannot go on: complete, aborted, or
    without its task list."""
    who = record.get("participant", "?")
    if record.get("completed"):
        raise StudyError(f"{who} has completed the study")
    if record.get("aborted"):
        raise StudyError(f"{who}'s study was aborted")
    items = record.get("task_list")
    if not isinstance(items, list) or not items:
        raise StudyError(f"{who}'s study record has no task list to go on with")
    try:
        tasks = tuple(Task(t["category"], t.get("prompt", ""), t.get("name", ""), bool(t.get("practice", False)),
                           t.get("conditions") or {}) for t in items)
    except (KeyError, TypeError, AttributeError) as e:
        raise StudyError(f"{who}'s study record has a damaged task list ({e})") from e
    done = [t.get("index") if isinstance(t, dict) else None for t in record["tasks"]]
    if any(not isinstance(i, int) or isinstance(i, bool) for i in done) or sorted(done) != list(range(len(done))) \
            or len(done) > len(tasks):
        raise StudyError(f"{who}'s study record has damaged task entries (indices {done})")
    return tasks, len(done)


def mark_resumed(record: dict, index: int, tasks) -> dict:
    """Note in the record that the study went on at task ``index`` after an interruption; the task that
    was running then is timed anew and its entry gets ``"restarted": true``."""
    from .recording import app_version, utc_now

    record.setdefault("resumed", []).append({"at": utc_now(), "task": index, "app_version": app_version()})
    if index < len(tasks):
        record.setdefault("restarted", [])
        if index not in record["restarted"]:
            record["restarted"].append(index)
    return record


def set_questionnaires(record: dict, sus, tlx) -> dict:
    """Score and store the answers; the record is then complete."""
    s = check_answers(sus, 10, "SUS")
    t = check_answers(tlx, 6, "NASA-TLX")
    record["sus"] = {"answers": s, "score": sus_score(s)}
    record["tlx"] = {"answers": t, "items": list(TLX_KEYS), "workload": round(tlx_workload(t), 4)}
    record["completed"] = True
    return record


def write_record(root, record: dict) -> Path:
    """Write ``root/<participant>/study.json`` atomically."""
    from .recording import utc_now

    record["modified"] = utc_now()
    p = Path(root) / record["participant"] / STUDY_JSON
    atomic_write_bytes(p, json.dumps(record, indent=1, allow_nan=False).encode())
    return p


def load_records(root) -> tuple[list[dict], list[str]]:
    """Every participant's record under ``root`` (sorted by participant) and warnings about
    folders that could not be read or are incomplete."""
    root = Path(root)
    if not root.is_dir():
        raise StudyError(f"study folder {root} does not exist")
    recs, warns = [], []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        f = d / STUDY_JSON
        if not f.exists():
            continue
        try:
            r = json.loads(f.read_text())
        except (OSError, ValueError) as e:
            warns.append(f"{f} is not valid JSON ({e}); skipped")
            continue
        if not isinstance(r, dict) or r.get("kind") != KIND:
            warns.append(f"{f} is not a study record; skipped")
            continue
        if not isinstance(r.get("format"), int) or r["format"] > FORMAT_VERSION:
            warns.append(f"{f} has study format {r.get('format')!r}; this version reads {FORMAT_VERSION}; skipped")
            continue
        problem = _record_problem(r)
        if problem:
            warns.append(f"{f} is damaged ({problem}); skipped")
            continue
        for key, score, fn in (("sus", "score", sus_score), ("tlx", "workload", tlx_workload)):
            q = r.get(key)
            if q is not None and q.get(score) is None:  # answers without their score (a record edited or made
                q[score] = round(fn(q["answers"]), 4)  # by hand): scored here, as the app scores them
        if not r.get("completed"):
            why = "aborted" if r.get("aborted") else "no questionnaires"
            warns.append(f"{r.get('participant', d.name)} did not complete the study ({why}); "
                         "their tasks are reported, their answers are missing")
        r["_dir"] = str(d)
        recs.append(r)
    recs.sort(key=lambda r: _natural(str(r.get("participant", ""))))
    same: dict[str, list[dict]] = {}
    for r in recs:
        same.setdefault(str(r.get("participant", "")).casefold(), []).append(r)
    for group in (g for g in same.values() if len(g) > 1):  # the same person twice? (one folder on macOS, Windows)
        ids = [str(r.get("participant")) for r in group]
        where = ", ".join(f"{i} in {Path(r['_dir']).name}/" for i, r in zip(ids, group))
        case = " but for case" if len(set(ids)) > 1 else ""
        warns.append(f"participant IDs that are the same{case} ({where}): one person twice? Each is reported as a "
                     "participant of its own")
    return recs, warns


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _record_problem(r: dict) -> str | None:
    """What in a record (hand-edited, say) the report cannot use, or None."""
    tasks = r.get("tasks")
    if tasks is not None and not isinstance(tasks, list):
        return "\"tasks\" is not a list"
    for i, t in enumerate(tasks or [], 1):
        if not isinstance(t, dict):
            return f"task {i} is not an object"
        if "index" in t and (isinstance(t["index"], bool) or not isinstance(t["index"], int)):
            return f"task {i} has the index {t['index']!r}, not a whole number"
        if t.get("conditions") is not None and not isinstance(t["conditions"], dict):
            return f"task {i} has conditions {t['conditions']!r}, not an object"
        for k in CONDITION_MEASURES:
            if t.get(k) is not None and not _number(t[k]):
                return f"task {i} has {k} {t[k]!r}, not a number"
    for key, n, name, score in (("sus", 10, "SUS", "score"), ("tlx", 6, "NASA-TLX", "workload")):
        q = r.get(key)
        if q is None:
            continue
        if not isinstance(q, dict):
            return f"the {name} answers are not an object"
        try:
            check_answers(q.get("answers"), n, name)
        except StudyError as e:
            return str(e)
        if q.get(score) is not None and not _number(q[score]):
            return f"the {name} {score} is {q[score]!r}, not a number"
    return None


def _natural(s: str):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]


# ----------------------------------------------------------------------------------------------
# the report
# ----------------------------------------------------------------------------------------------

CSV_COLUMNS = (["participant", "task", "name", "category", "practice", "restarted", *[f"condition_{k}" for k in CONDITIONS],
                "seconds", "views", "edits", "steps", *INTERACTION_KEYS, "sus_score"] + [f"sus_q{i}" for i in range(1, 11)] + [f"tlx_{k}" for k in TLX_KEYS]
               + ["tlx_workload", "completed", "session", "mesh", "storyboard", "folder"])


def rows_of(records: list[dict], boards: dict | None = None) -> list[dict]:
    """One row per participant and task (``CSV_COLUMNS``); ``boards`` (from ``storyboards``):
    each task's storyboard, as the ``storyboard`` column gives it (relative to the report). ``folder``
    is the participant's folder in the study (``session`` and ``mesh`` are in it), which tells apart
    two participants whose IDs are the same."""
    rows = []
    for ri, r in enumerate(records):
        sus = (r.get("sus") or {}).get("answers") or [None] * 10
        tlx = (r.get("tlx") or {}).get("answers") or [None] * 6
        base = {"participant": r.get("participant"), "sus_score": (r.get("sus") or {}).get("score"),
                "tlx_workload": (r.get("tlx") or {}).get("workload"), "completed": int(bool(r.get("completed"))),
                "folder": Path(r["_dir"]).name if r.get("_dir") else None}
        base.update({f"sus_q{i + 1}": v for i, v in enumerate(sus)})
        base.update({f"tlx_{k}": v for k, v in zip(TLX_KEYS, tlx)})
        if not r.get("tasks"):  # no task done (aborted during the first): a row all the same, its task empty
            rows.append({**dict.fromkeys(CSV_COLUMNS), **base})
        for ti, t in enumerate(r.get("tasks") or []):
            row = dict(base)
            row.update({"task": int(t.get("index", 0)) + 1, "name": t.get("name"), "category": t.get("category"),
                        "practice": int(bool(t.get("practice"))), "restarted": int(bool(t.get("restarted"))),
                        "seconds": t.get("seconds"),
                        "views": t.get("views"), "edits": t.get("edits"), "steps": t.get("steps"),
                        "session": t.get("session"), "mesh": t.get("mesh")})
            row.update({k: t.get(k) for k in INTERACTION_KEYS})
            board = (boards or {}).get((ri, ti))
            row["storyboard"] = None if board is None else f"{board.parent.name}/{board.name}"
            cond = t.get("conditions") or {}
            row.update({f"condition_{k}": int(cond[k]) if k in cond else None for k in CONDITIONS})
            rows.append(row)
    return rows


def question_stats(records: list[dict]) -> dict[str, list[dict]]:
    """Per question: n, mean, s.d. (ddof 1; 0 for one answer) and s.e.m., over the participants
    who answered."""
    out = {"sus": [], "tlx": []}
    for key, n, labels in (("sus", 10, [f"Q{i}" for i in range(1, 11)]),
                           ("tlx", 6, [f"Q{i}" for i in range(1, 7)])):
        answers = np.array([r[key]["answers"] for r in records if r.get(key) and r[key].get("answers")], float)
        for i in range(n):
            col = answers[:, i] if len(answers) else np.zeros(0)
            m = float(col.mean()) if len(col) else None
            sd = float(col.std(ddof=1)) if len(col) > 1 else 0.0
            out[key].append({"question": labels[i], "n": int(len(col)), "mean": m, "std": sd,
                             "sem": sd / math.sqrt(len(col)) if len(col) else 0.0,
                             "text": SUS_ITEMS[i] if key == "sus" else TLX_ITEMS[i].title})
    return out


def bar_chart(stats: list[dict], title: str, path, error: str = "std", colors=None, legend=None,
              xlabels=None) -> Path:
    """A bar chart of the mean score per question with error bars (``error``: "std" or "sem"),
    y from 0 to 5 (the paper's Fig. 11-12), saved as a PNG with matplotlib's Agg canvas."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Patch
    except ImportError as e:  # pragma: no cover
        raise RuntimeError("the study report needs matplotlib (pip install matplotlib)") from e
    fig = Figure(figsize=(max(4.0, 0.55 * len(stats) + 1.5), 3.4), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    x = np.arange(1, len(stats) + 1)
    means = np.array([0.0 if s["mean"] is None else s["mean"] for s in stats])
    errs = np.array([s[error] for s in stats])
    ax.bar(x, means, yerr=errs, capsize=3, color=colors or "#4c72b0", edgecolor="#222222", linewidth=0.5,
           error_kw={"elinewidth": 0.8})
    for xi, m in zip(x, means):
        ax.text(xi, 0.08, f"{m:.2f}", ha="center", va="bottom", fontsize=7, color="white")
    ax.set_xticks(x)
    ax.set_xticklabels(xlabels or [s["question"] for s in stats], fontsize=8)
    ax.set_ylim(0, 6.4)
    ax.set_yticks([0, 1, 2, 3, 4, 5])
    ax.set_ylabel("mean score (5-point scale)")
    n = max((s["n"] for s in stats), default=0)
    bars = "\u00b11 s.d." if error == "std" else "\u00b11 s.e.m."
    ax.set_title(f"{title} (n = {n}; error bars: {bars})", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    if legend:
        ax.legend(handles=[Patch(color=c, label=lab) for c, lab in legend], fontsize=7, loc="upper center",
                  ncol=len(legend), frameon=False)
    fig.tight_layout()
    path = Path(path)
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())  # as every other file of the report: never half a chart
    return path


def gallery(records: list[dict], path, size: int = 200) -> Path:
    """A PNG of the final shape of every (non-practice) task, one row per participant, rendered
    with ``model.render`` (shaded, view az 30 el 20) and labelled."""
    import cv2
    import trimesh

    from .cameras import View
    from .render import Renderer, shade

    view = View(30.0, 20.0)
    rows = []
    for r in records:
        cells = []
        for t in r.get("tasks") or []:
            if t.get("practice"):
                continue
            img = np.full((size, size), 255, np.uint8)
            label = f"{r.get('participant')} {t.get('name')}"
            mesh_rel = t.get("mesh")
            if mesh_rel and (Path(r["_dir"]) / mesh_rel).exists():
                try:
                    mesh = trimesh.load(Path(r["_dir"]) / mesh_rel, process=False, force="mesh")
                    if len(mesh.faces):
                        img = cv2.resize(shade(Renderer(mesh).render(view, back=False)), (size, size),
                                         interpolation=cv2.INTER_AREA)
                except Exception as e:  # a broken mesh file: an empty cell, said in the label
                    log.warning("cannot render %s: %s", mesh_rel, e)
                    label += " (unreadable)"
            else:
                label += " (no shape)"
            secs = t.get("seconds")
            sub = f"{int(secs // 60)}:{int(secs % 60):02d}, {t.get('views')} views" if secs is not None else ""
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
            cv2.putText(img, label, (5, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (30, 30, 30), 1, cv2.LINE_AA)
            cv2.putText(img, sub, (5, size - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (90, 90, 90), 1, cv2.LINE_AA)
            cells.append(img)
        if cells:
            rows.append(cells)
    cols = max((len(c) for c in rows), default=1)
    out = np.full((max(1, len(rows)) * (size + 4), cols * (size + 4), 3), 255, np.uint8)
    for i, cells in enumerate(rows):
        for j, c in enumerate(cells):
            y, x = i * (size + 4) + 2, j * (size + 4) + 2
            out[y : y + size, x : x + size] = c
            cv2.rectangle(out, (x - 1, y - 1), (x + size, y + size), (200, 200, 200), 1)
    path = Path(path)
    ok, buf = cv2.imencode(".png", out)
    atomic_write_bytes(path, buf.tobytes())
    return path


def storyboards(records: list[dict], out: Path) -> tuple[list[Path], list[str], dict]:
    """A storyboard (``model.storyboard``: one PNG, or pages ``<name>_page2.png``, ... for a long
    session) per recorded task session, as ``out/<participant>_<session>.png``; a session that
    cannot be read is a warning. Returns the files, the warnings and ``{(record index, task index):
    first page}``.

    Every name is unique, compared as a case-insensitive file system compares them, so no board
    replaces another: participants whose IDs are the same (but for case, or a copied folder) are
    named by their folders instead (``P2-backup_task1_chair.png``), and a name still taken gets
    ``-2``, ``-3``, ... (``p1_task1_chair-2.png``), each said in a warning. The names follow the
    records' order (by participant, then folder), so the same study gets the same names."""
    from .recording import load_session
    from .storyboard import page_paths, storyboard

    shared: dict[str, int] = {}
    for r in records:
        key = str(r.get("participant")).casefold()
        shared[key] = shared.get(key, 0) + 1
    files, warns, boards, taken = [], [], {}, set()
    for ri, r in enumerate(records):
        pid, folder = str(r.get("participant")), Path(r["_dir"]).name
        prefix = folder if shared[pid.casefold()] > 1 else pid
        renamed = []
        for ti, t in enumerate(r.get("tasks") or []):
            name = t.get("session")
            if not name:
                continue
            try:
                sf = load_session(Path(r["_dir"]) / name)
                stem = re.sub(r"[^\w.-]", "_", f"{prefix}_{name}")
                n, k = len(sf.steps) or 1, 1
                while True:
                    board = Path(out) / (f"{stem}.png" if k == 1 else f"{stem}-{k}.png")
                    pages = page_paths(board, n)
                    if not any(p.name.casefold() in taken for p in pages):
                        break
                    k += 1
                taken.update(p.name.casefold() for p in pages)
                written = storyboard(sf, board)
                files += written
                boards[(ri, ti)] = written[0]
                if prefix != pid or k > 1:
                    renamed.append(board.name)
            except (ValueError, OSError) as e:
                warns.append(f"{pid} {name}: no storyboard ({e})")
        if renamed:
            warns.append(f"{pid} in {folder}/: storyboards named {', '.join(renamed)}, as {pid}_<task>.png "
                         "is another participant's name too (or the same but for case)")
    return files, warns, boards


def _write_csv(path: Path, rows: list[dict], columns) -> Path:
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    atomic_write_bytes(path, buf.getvalue().encode())
    return path


CONDITION_MEASURES = ("seconds", "views", "edits", "steps", *INTERACTION_KEYS)
"""The task measures ``by_condition`` averages."""


def by_condition(rows: list[dict]) -> list[dict]:
    """Per condition a task fixed and its value (practice tasks left out): the number of tasks and
    participants and the mean and s.d. (ddof 1; 0 for one task) of each of ``CONDITION_MEASURES``
    over the tasks that recorded it. Empty when no task fixed a condition."""
    out = []
    for k in CONDITIONS:
        col = f"condition_{k}"
        for value in (1, 0):
            sel = [r for r in rows if r.get(col) == value and not r.get("practice")]
            if not sel:
                continue
            row = {"condition": k, "value": value, "tasks": len(sel),
                   "participants": len({r.get("participant") for r in sel})}
            for m in CONDITION_MEASURES:
                vals = np.array([float(r[m]) for r in sel if r.get(m) is not None], float)
                row[f"{m}_mean"] = float(vals.mean()) if len(vals) else None
                row[f"{m}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else (0.0 if len(vals) else None)
            out.append(row)
    return out


def report(root, out, error: str = "std") -> dict:
    """Aggregate every participant under ``root`` into ``out`` (see ``model.recording_cli``).
    Returns ``{"participants", "rows", "files", "warnings", "sus_mean", "tlx_workload_mean"}``."""
    if error not in ("std", "sem"):
        raise StudyError(f"error bars are 'std' or 'sem', got {error!r}")
    records, warns = load_records(root)
    if not records:
        why = f": {'; '.join(warns)}" if warns else ""
        raise StudyError(f"no usable participant records (<participant>/{STUDY_JSON}) under {root}{why}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    board_files, board_warns, boards = storyboards(records, out / "storyboards")
    rows = rows_of(records, boards)
    files = [_write_csv(out / "study.csv", rows, CSV_COLUMNS)]
    cond_rows = by_condition(rows)
    if cond_rows:
        files.append(_write_csv(out / "by_condition.csv", cond_rows, ["condition", "value", "tasks", "participants"]
                                + [f"{m}_{s}" for m in CONDITION_MEASURES for s in ("mean", "std")]))
    stats = question_stats(records)
    qrows = [dict(s, questionnaire=k) for k in ("sus", "tlx") for s in stats[k]]
    files.append(_write_csv(out / "questions.csv", qrows, ["questionnaire", "question", "text", "n", "mean", "std", "sem"]))
    good, bad = "#55a868", "#dd8452"
    files.append(bar_chart(stats["sus"], "SUS: mean score per question", out / "sus.png", error,
                           colors=[good if i % 2 == 0 else bad for i in range(10)],
                           legend=[(good, "odd: higher is better"), (bad, "even: lower is better")]))
    files.append(bar_chart(stats["tlx"], "NASA-TLX: mean score per question", out / "tlx.png", error,
                           colors=[good if k == "performance" else bad for k in TLX_KEYS],
                           legend=[(good, "Q4 Performance: higher is better"), (bad, "others: lower is better")],
                           xlabels=[f"Q{i + 1}\n{t.title.split()[0]}" for i, t in enumerate(TLX_ITEMS)]))
    files.append(gallery(records, out / "gallery.png"))
    files += board_files
    warns = warns + board_warns
    sus_scores = [r["sus"]["score"] for r in records if r.get("sus")]
    work = [r["tlx"]["workload"] for r in records if r.get("tlx")]
    summary = {
        "participants": len(records), "rows": len(rows), "warnings": warns,
        "sus_mean": float(np.mean(sus_scores)) if sus_scores else None,
        "sus_std": float(np.std(sus_scores, ddof=1)) if len(sus_scores) > 1 else (0.0 if sus_scores else None),
        "tlx_workload_mean": float(np.mean(work)) if work else None,
        "tlx_items": [TLX_ITEMS[i].title for i in range(6)],
        "questions": stats,
        "mean_seconds_per_category": {c: float(np.mean([r["seconds"] for r in rows if r["category"] == c
                                                        and not r["practice"] and r["seconds"] is not None]))
                                      for c in CATEGORIES if any(r["category"] == c and not r["practice"]
                                                                 and r["seconds"] is not None for r in rows)},
    }
    p = out / "summary.json"
    atomic_write_bytes(p, json.dumps(summary, indent=1, default=lambda o: None).encode())
    files.append(p)
    summary["files"] = [str(f) for f in files]
    return summary
