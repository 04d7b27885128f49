#!/usr/bin/env bash
# The soak of issue 13: one million steps of a 50-follower team among obstacles, resident
# memory sampled every 100 000 steps (it must stay flat) and the state checked for NaN.
# Takes a few minutes on two cores; run by hand, not in CI:
#
#     scripts/soak.sh [STEPS] [EVERY]
#
# Prints the machine, then the soak's table (scripts/soak.rs); exits as the soak does.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(uname -sr), $(rustc --version)"
cargo build --release -p formation-core --example soak --quiet
exec "${CARGO_TARGET_DIR:-target}/release/examples/soak" "${1:-1000000}" "${2:-100000}"
