//! `formation-cli validate`: load and check a scenario, optionally describe it.

use clap::Args;
use formation_core::{Scenario, Simulation};

use crate::output::print;
use crate::{Failure, ScenarioArgs};

/// Arguments of `validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Print the map's cell counts and the team size as JSON.
    #[arg(long)]
    json: bool,
    /// Print the effective scenario with every default filled in.
    #[arg(long)]
    print: bool,
}

pub fn validate(args: &ValidateArgs) -> Result<(), Failure> {
    let scenario = Scenario::from_file(&args.scenario.scenario, &args.scenario.overrides()?)
        .map_err(formation_core::Error::from)?;
    let sim = Simulation::new(&scenario)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    if args.print {
        print(&scenario.to_toml());
    }
    if args.json {
        let g = &sim.world().grid;
        let c = g.counts();
        let doc = serde_json::json!({
            "width_cells": g.width(),
            "height_cells": g.height(),
            "resolution_m": g.resolution(),
            "occupied_cells": c.occupied,
            "free_cells": c.free,
            "unknown_cells": c.unknown,
            "n_robots": sim.n_robots(),
        });
        print(&format!("{doc}\n"));
    }
    if !args.print && !args.json {
        print(&format!("{}: ok ({} robots)\n", args.scenario.scenario.display(), sim.n_robots()));
    }
    Ok(())
}
