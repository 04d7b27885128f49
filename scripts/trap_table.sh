#!/usr/bin/env bash
# Prints the trap-world table of worlds/README.md: arrived_fraction (and collisions) for every
# trap world, both robot kinds, and every tracking mode. Usage: bash scripts/trap_table.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p formation-cli
bin=${CARGO_TARGET_DIR:-target}/release/formation-cli
printf '| world | kind | off | v1 | v2 | los |\n|---|---|---|---|---|---|\n'
for w in cup gap s_corridor pillars rooms spiral; do
  for kind in holonomic differential; do
    file=worlds/traps/$w.toml
    [ "$kind" = differential ] && file=worlds/traps/${w}_diff.toml
    row="| $w | $kind |"
    for mode in off v1 v2 los; do
      m=$(mktemp --suffix=.json)
      "$bin" run "$file" --set tracking.mode="$mode" --metrics "$m" >/dev/null
      row="$row $(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(f\"{d['arrived_fraction']:.2f} ({d['collisions']})\")" "$m") |"
      rm -f "$m"
    done
    echo "$row"
  done
done
