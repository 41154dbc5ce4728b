#!/usr/bin/env bash
# The chair recipe's spread between two training runs on one CPU (issue 3; RESULTS.md 2026-12-24, third round):
#   bash scripts/chair_spread.sh [OUT_DIR]      (OUT_DIR default results/v29)
# is scripts/spread.sh chair [OUT_DIR]: it trains or resumes runs/chair_s0 and runs/chair_s10 (seed 10) side by
# side, then checks seed 10 against seed 0 and each against the bundled chair; see spread.sh.
exec bash "$(dirname "$0")/spread.sh" chair "$@"
