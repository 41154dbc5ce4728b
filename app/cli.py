"""The ``ga-sketching`` console script.

``ga-sketching`` alone or ``ga-sketching app`` starts the desktop window; every other command is
the headless command line of ``model.cli`` (which never imports Qt).
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] == "app":
        rest = argv[1:]
        splash = None
        if not {"-h", "--help", "--no-splash"} & set(rest):
            from . import splash as splash_screen  # PySide6 only: shown before torch and VTK are imported

            splash = splash_screen.start()
            splash.step("Loading the model code\u2026")
        from .main_window import run

        return run(rest, splash=splash)
    from model.cli import main as headless

    return headless(argv)


if __name__ == "__main__":
    sys.exit(main())
