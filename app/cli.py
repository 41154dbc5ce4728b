"""The ``ga-sketching`` console script.

``ga-sketching`` alone or ``ga-sketching app`` starts the desktop window; every other command is
the headless command line of ``model.cli`` (which never imports Qt). A file or an app option given
without a command (``ga-sketching FILE``, as a desktop file association calls it, or
``ga-sketching --category airplane``) starts the window too, as ``ga-sketching app`` would.
"""

from __future__ import annotations

import os
import sys

HEADLESS_COMMANDS = frozenset({
    "bench", "data", "eval", "eval-compare", "eval-completion", "eval-merge", "eval-table", "export-weights",
    "figure", "reconstruct", "session", "shadows", "study", "train", "weights",
})
"""``model.cli``'s commands (kept here so that choosing costs no import; a test checks they match)."""

APP_OPTIONS = frozenset({
    "--category", "--device", "--no-autosave", "--no-splash", "--open", "--quit-after", "--random-weights",
    "--resolution", "--study", "--sync", "--tasks", "--threads", "--weights",
})
"""``ga-sketching app``'s own options (``-h`` and ``-v`` are the headless command line's too; a test checks them)."""

_SHARED_FLAGS = ("-v", "--verbose")


def route(argv: list[str]) -> tuple[str, list[str]] | str:
    """Where ``argv`` goes: ``("app", args)`` for the window, ``("headless", argv)`` for ``model.cli``, or an
    error message (a word that is neither a command nor a file)."""
    if argv and argv[0] == "app":
        return "app", argv[1:]
    i = 0
    while i < len(argv) and argv[i] in _SHARED_FLAGS:
        i += 1
    if i == len(argv):
        return "app", argv  # ``ga-sketching`` or ``ga-sketching -v``
    first = argv[i]
    if first in HEADLESS_COMMANDS:
        return "headless", argv
    if first.startswith("-"):
        if first.split("=", 1)[0] in APP_OPTIONS:
            return "app", argv
        return "headless", argv  # -h, or an option neither knows: model.cli says so
    if os.path.exists(first):
        return "app", argv
    commands = ", ".join(sorted(HEADLESS_COMMANDS))
    if os.sep in first or "/" in first or os.path.splitext(first)[1]:
        return (f"error: cannot open {first}: there is no such file or folder (to open a session, sketch image, "
                f"point cloud or mesh in the app: ga-sketching app FILE)")
    return (f"error: {first!r} is not a command ({commands}, or app for the window) nor a file here; "
            f"to open a file in the app: ga-sketching app FILE")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    where = route(argv)
    if isinstance(where, str):
        print(where, file=sys.stderr)
        return 2
    kind, rest = where
    if kind == "app":
        splash = None
        if not {"-h", "--help", "--no-splash"} & set(rest):
            from . import splash as splash_screen  # PySide6 only: shown before torch and VTK are imported

            splash = splash_screen.start()
            splash.step("Loading the model code\u2026")
        from .main_window import run

        return run(rest, splash=splash)
    if rest[:1] in (["-h"], ["--help"]):  # model.cli's help lists only the headless commands
        print("ga-sketching [app] [FILE] [--category chair|airplane|animal] ...: the desktop window, opening FILE "
              "(a session, sketch image, point cloud or mesh) if given; ga-sketching app --help lists its options.\n"
              "The other commands are the headless tools:\n")
    from model.cli import main as headless

    return headless(rest)


if __name__ == "__main__":
    sys.exit(main())
