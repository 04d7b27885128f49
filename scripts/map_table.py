#!/usr/bin/env python3
"""The map-scenario table of worlds/README.md: every scenario under worlds/maps/, run as
shipped and with `physics.contacts = "none"`, through the CLI (build it first:
`cargo build --release -p formation-cli`). Prints a Markdown table.

    python3 scripts/map_table.py [--cli target/release/formation-cli] [--set KEY=V ...]
"""
import argparse
import json
import pathlib
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent


def run(cli: str, scenario: pathlib.Path, sets: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "m.json"
        args = [cli, "run", str(scenario), "--metrics", str(out)]
        for s in sets:
            args += ["--set", s]
        subprocess.run(args, check=True, capture_output=True)
        return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default=str(ROOT / "target/release/formation-cli"))
    ap.add_argument("--set", action="append", default=[], help="an extra override for every run")
    a = ap.parse_args()
    print("| scenario | contacts | arrived | collisions | min clearance (m) | min pair (m) | steps |")
    print("|---|---|---|---|---|---|---|")
    for scenario in sorted((ROOT / "worlds/maps").glob("*.toml")):
        for model in ["resolve", "none"]:
            m = run(a.cli, scenario, a.set + [f'physics.contacts="{model}"'])
            print(
                f"| `{scenario.name}` | {model} | {m.get('arrived', '–')} of {m['n_followers']} | {m['collisions']} "
                f"| {m['min_obstacle_clearance_m']:.3f} | {m.get('min_pair_distance_m', float('nan')):.3f} | {m['steps']} |"
            )


if __name__ == "__main__":
    main()
