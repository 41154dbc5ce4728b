"""Running ``ga-sketching`` commands in-process for the bad-input tests (tests/test_bad_input.py,
tests/test_cli_input.py)."""

import pytest


def cli(argv) -> int:
    """``model.cli.main`` on ``argv`` (paths and numbers turned into text): its exit status."""
    from model.cli import main

    return main([str(a) for a in argv])


def usage_error(argv, capsys) -> str:
    """argparse's refusal of ``argv``: exit status 2, its message."""
    with pytest.raises(SystemExit) as e:
        cli(argv)
    assert e.value.code == 2
    return capsys.readouterr().err
