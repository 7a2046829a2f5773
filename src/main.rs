//! `flexlink`: the command-line front of the library. It parses, calls the library, prints.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use flexlink::output::atomic::{check_output_dir, Staging};
use flexlink::output::json::to_json;
use flexlink::output::tables;
use flexlink::scenario::Scenario;
use flexlink::study::{self, DesignReport, RunSummary};

#[derive(Parser)]
#[command(
    name = "flexlink",
    version,
    about = "PI sliding-mode control of a flexible single-link arm (Rachidi & Bououlid Idrissi, 2014)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Output directory of the paper study (when no subcommand is given).
    #[arg(short, long, default_value = "out")]
    output: PathBuf,
}

#[derive(Subcommand)]
enum Command {
    /// Model and sliding-surface design of a scenario (the paper's arm without a file).
    Design {
        /// Scenario file (TOML).
        scenario: Option<PathBuf>,
        /// Print one JSON object instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop simulation of a scenario: timeseries.csv and summary.json.
    Simulate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output directory.
        #[arg(short, long, default_value = "out/simulate")]
        output: PathBuf,
        /// Write only summary.json.
        #[arg(long)]
        summary_only: bool,
    },
    /// The paper's study: Figures 2-6, summary.json and report.html.
    Paper {
        /// Output directory.
        #[arg(short, long, default_value = "out")]
        output: PathBuf,
    },
    /// Monte Carlo or grid robustness sweep over a scenario's [sweep] section.
    Sweep {
        /// Scenario file (TOML) with a [sweep] section.
        scenario: PathBuf,
        /// Number of Monte Carlo samples (overrides [sweep] samples).
        #[arg(long)]
        samples: Option<usize>,
        /// Random seed (overrides [sweep] seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Run only slice K of N (1-based), e.g. 2/8, for job arrays.
        #[arg(long)]
        shard: Option<String>,
        /// Output directory.
        #[arg(short, long, default_value = "out/sweep")]
        output: PathBuf,
    },
    /// Merge the outputs of sweep shards into one result.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(short, long, default_value = "out/merged")]
        output: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let _ = ctrlc::set_handler(flexlink::interrupt::request_interrupt);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn load(path: Option<&Path>) -> Result<Scenario> {
    Ok(match path {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    })
}

fn origin(path: Option<&Path>) -> String {
    match path {
        Some(p) => format!("scenario {}", p.display()),
        None => "built-in paper scenario".to_string(),
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Design { scenario, json }) => {
            let s = load(scenario.as_deref())?;
            let d = study::design(&s).with_context(|| origin(scenario.as_deref()))?;
            // The law is built too, so that a law the design cannot carry (law 2 on an
            // ill-conditioned canonical form) is reported here rather than at simulation time.
            study::run::build_law(&s, &d).with_context(|| origin(scenario.as_deref()))?;
            warn_conditioning(&d);
            let report = DesignReport::new(&d);
            if json {
                print!("{}", flexlink::output::json::to_json(&report)?);
            } else {
                print!("{}", tables::design_tables(&s, &report));
            }
            Ok(())
        }
        Some(Command::Simulate {
            scenario,
            output,
            summary_only,
        }) => {
            let s = load(Some(&scenario))?;
            check_output_dir(&output)?;
            let nothing = |e: flexlink::Error| match e {
                flexlink::Error::Interrupted { completed } => flexlink::Error::Interrupted {
                    completed: format!("{completed}; nothing was written to {}", output.display()),
                },
                e => e,
            };
            let with_origin = || origin(Some(&scenario));
            let mut stage;
            let line;
            if summary_only {
                // The streaming path: the same metrics, without keeping the signals.
                let r = study::run::run_scenario_metrics(&s, true)
                    .map_err(nothing)
                    .with_context(with_origin)?;
                warn_conditioning(&r.designed);
                let summary = RunSummary::from_metrics(&s, &r);
                stage = Staging::new(&output)?;
                stage.write("summary.json", to_json(&summary)?.as_bytes())?;
                line = tables::run_line(&summary);
            } else {
                let designed = study::design(&s).with_context(with_origin)?;
                let r = study::run::run_designed(&s, designed, true)
                    .map_err(nothing)
                    .with_context(with_origin)?;
                warn_conditioning(&r.designed);
                stage = Staging::new(&output)?;
                let (_, file) = stage.create("timeseries.csv")?;
                flexlink::output::csv::write_timeseries(file, &r)?;
                let summary = RunSummary::new(&s, &r);
                stage.write("summary.json", to_json(&summary)?.as_bytes())?;
                line = tables::run_line(&summary);
            }
            let files = stage.commit()?;
            print!("{line}");
            for f in files {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
        Some(Command::Paper { output }) => paper(&output),
        None => paper(&cli.output),
        Some(Command::Sweep {
            scenario,
            samples,
            seed,
            shard,
            output,
        }) => {
            let s = load(Some(&scenario))?;
            check_output_dir(&output)?;
            let shard = match shard {
                Some(text) => Some(flexlink::study::sweep::Shard::parse(&text)?),
                None => None,
            };
            let report = flexlink::study::sweep::run_cli(&s, samples, seed, shard, &output)?;
            println!("{report}");
            Ok(())
        }
        Some(Command::Merge { dirs, output }) => {
            check_output_dir(&output)?;
            let report = flexlink::study::sweep::merge_cli(&dirs, &output)?;
            println!("{report}");
            Ok(())
        }
    }
}

fn paper(output: &Path) -> Result<()> {
    check_output_dir(output)?;
    let report = flexlink::study::paper::run_cli(output).context("paper study")?;
    println!("{report}");
    Ok(())
}

fn warn_conditioning(d: &study::Designed) {
    if let Some(why) = &d.surface.canonical.unavailable {
        eprintln!("warning: canonical route unavailable: {why}");
    } else if d.surface.canonical.condition > 1e6 {
        eprintln!(
            "warning: cond(P) = {:.2e}: canonical-coordinate quantities (sigma, law 2) carry about {:.0} significant digits",
            d.surface.canonical.condition,
            16.0 - d.surface.canonical.condition.log10()
        );
    }
}
