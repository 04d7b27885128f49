#!/usr/bin/env bash
# Regenerates the chapter 5 gallery (docs/thesis/: figures and numbers.md) from the shipped
# scenarios of worlds/thesis/. Needs matplotlib for the Test 4 plot. Usage:
#   bash scripts/thesis_figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p formation-cli
python3 scripts/thesis_figures.py
