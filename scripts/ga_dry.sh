#!/usr/bin/env bash
# A stand-in for ga-sketching that parses its arguments with the real CLI parser, prints the
# command and runs nothing: `GA=scripts/ga_dry.sh bash scripts/retrain_grid.sh ours /tmp/x` checks a
# whole training chain's flags in seconds (tests/test_scripts.py does).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}" "${PYTHON:-$here/.venv/bin/python}" -c "
import os, sys
from model.cli import build_parser
build_parser().parse_args(sys.argv[1:])
# one write of the whole line: jobs run side by side share the pipe, and print() under PYTHONUNBUFFERED
# writes each word apart, so their lines came out interleaved
os.write(1, (' '.join(['ga-sketching', *sys.argv[1:]]) + '\n').encode())
" "$@"
