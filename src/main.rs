//! `crane-dobc-fmu`: runs the packaged CraneController and CranePlant FMUs in closed loop
//! through the rust-fmi importer: the paper's Table 1 and figures (`paper`), one run
//! (`simulate`) or many (`sweep`), the operating envelope of a gain set (`envelope`), tuned
//! gains (`tune`), the soft cart start (`softstart`), an FMU's reference experiments judged
//! signal by signal (`verify`) and the FMI Cross-Check tree (`cross-check`). This file is the
//! argument parser: each
//! command's options and printing are in its module of `src/cli/`, its work in the library
//! (whose docs list the modules behind each; the Python package calls the same code). The test
//! below keeps every list equal to the `Command` enum.

#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use crane_dobc_fmu::options::OptionArgs;
use crane_dobc_fmu::spec::{RunRequest, RunSpec, Setting};

mod cli;

use cli::FmuArgs;
use cli::crosscheck::CrossCheckArgs;
use cli::envelope::EnvelopeArgs;
use cli::paper::PaperArgs;
use cli::simulate::SimulateArgs;
use cli::softstart::SoftstartArgs;
use cli::sweep::SweepArgs;
use cli::tune::TuneArgs;
use cli::verify::VerifyArgs;

/// Closed-loop co-simulation of the crane FMUs (anti-sway DOBC of Wu, Xu & He 2020) through a
/// native FMI 2.0 master.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Reproduce Table 1 (simulation part) and Figs. 2-9: DOBC (published and theory
    /// exponents) on G1, G2.1, G2.2 and EDC, PSCDC on G1, with disturbance_hold = 1.
    Paper(PaperArgs),
    /// One closed-loop run from options and/or a scenario file; writes CSV and figures and
    /// prints the metrics.
    Simulate(SimulateArgs),
    /// Many runs over a grid and/or Monte Carlo samples of any parameters, in parallel;
    /// writes one metrics row per run and a summary.
    Sweep(SweepArgs),
    /// The operating envelope of a gain set: a grid of any two parameters (e.g. plant.m
    /// against plant.l), run in parallel; a heatmap per metric with the pass region against
    /// the limits, envelope.csv and a summary (fraction passing, worst cell, border).
    Envelope(EnvelopeArgs),
    /// Optimize the DOBC gains for a crane and a set of scenarios: minimize the worst-case
    /// settling time subject to θmax, Fmax, Hurwitz-margin and run-completion constraints
    /// (particle swarm, seeded); writes gains.toml, a convergence plot and a before/after
    /// table.
    Tune(TuneArgs),
    /// Remark 4's soft cart start: θmax and settling time against the transport distance,
    /// with the paper's step target and with soft_start_time = 10 s·√(|p_d − x0|/30 m) (G1, published
    /// rule); writes a table and a figure.
    Softstart(SoftstartArgs),
    /// Run an FMU's reference experiments (its FMI-LS-REF material, or --experiments FILE)
    /// and judge every reference signal by its stated tolerance and the Cross-Check ε-band;
    /// prints a table, writes <case>_out.csv, summary.md and JUnit XML; exit 0 all passed,
    /// 1 a check failed, 2 an error.
    Verify(VerifyArgs),
    /// Export the FMI Cross-Check tree of the two FMI 2.0 FMUs:
    /// fmus/2.0/{cs,me}/linux64/crane-dobc-fmu/<version>/<Model>/ with the FMU, _in.csv,
    /// _ref.csv, _ref.opt, ReadMe.md and LICENSE.txt (default-parameter cases at FMPy's 32 ms).
    CrossCheck(CrossCheckArgs),
}

/// What one run is; shared by `simulate` and `sweep`. Later sources win: scenario preset,
/// then the file, then these options, then --set.
#[derive(Args, Debug)]
struct RunArgs {
    /// Scenario file (TOML or JSON, by extension) with any of: scenario, the options below by
    /// name (law, disturbance_hold, p_d, h, coupling, ...; old spellings such as hold, pd too)
    /// and tables [both], [controller], [plant]
    #[arg(long, short = 'c', value_name = "FILE")]
    config: Option<PathBuf>,
    /// Paper scenario preset (payload mass on both FMUs, target p_d, disturbance profile):
    /// G1, G2.1, G2.2 or none [default: the file's, else G1]
    #[arg(long)]
    scenario: Option<String>,
    // The named options (--law, --hold, --pd, --h, --coupling, ...), declared once in
    // `options::RUN_OPTIONS` for the CLI, scenario files and Python.
    #[command(flatten)]
    options: OptionArgs,
    /// Set any parameter or input by name: controller.NAME=V, plant.NAME=V, or NAME=V for
    /// every FMU that has it (e.g. --set controller.k1=1.2 --set plant.m=20 --set l=3)
    #[arg(long = "set", short = 's', value_name = "NAME=VALUE")]
    set: Vec<Setting>,
    #[command(flatten)]
    fmus: FmuArgs,
}

impl RunArgs {
    fn request(&self) -> RunRequest {
        RunRequest {
            config: self.config.clone(),
            scenario: self.scenario.clone(),
            options: self.options.0,
            set: self.set.clone(),
        }
    }

    fn spec(&self) -> Result<RunSpec> {
        self.request().spec()
    }
}

fn main() -> ExitCode {
    crane_dobc_fmu::capture::install();
    let cli = Cli::parse();
    let done = |r: Result<()>| r.map(|()| true);
    let (result, error_code) = match cli.command {
        Command::Paper(a) => (done(cli::paper::run(&a)), 1),
        Command::Simulate(a) => (done(cli::simulate::run(&a)), 1),
        Command::Sweep(a) => (done(cli::sweep::run(&a)), 1),
        Command::Envelope(a) => (done(cli::envelope::run(&a)), 1),
        Command::Tune(a) => (done(cli::tune::run(&a)), 1),
        Command::Softstart(a) => (done(cli::softstart::run(&a)), 1),
        // verify tells a failed check (1) from a run it could not do (2), as test tools do
        Command::Verify(a) => (cli::verify::run(&a), 2),
        Command::CrossCheck(a) => (done(cli::crosscheck::run(&a)), 1),
    };
    // Every FMU is unloaded by now: the extracted archives go with this process's folder.
    crane_dobc_fmu::scratch::remove();
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(error_code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;
    use clap::Parser;
    use clap::error::ErrorKind;

    /// The subcommands clap knows, in declaration order.
    fn commands() -> Vec<String> {
        Cli::command()
            .get_subcommands()
            .map(|c| c.get_name().to_string())
            .collect()
    }

    /// The `` `name` `` items of a list: each line that starts (after `prefix`) with a
    /// backquoted word.
    fn listed(text: &str, prefix: &str) -> Vec<String> {
        text.lines()
            .filter_map(|l| l.strip_prefix(prefix))
            .filter_map(|l| l.strip_prefix('`'))
            .filter_map(|l| l.split_once('`'))
            .map(|(name, _)| name.to_string())
            .collect()
    }

    /// The backquoted words in the first parenthesis after `marker` in `text`.
    fn named_after(text: &str, marker: &str) -> Vec<String> {
        let start = text
            .find(marker)
            .unwrap_or_else(|| panic!("{marker:?} not found"));
        let rest = &text[start + marker.len()..];
        let open = rest.find('(').expect("a parenthesis after the marker");
        let close = open + rest[open..].find(')').expect("a closing parenthesis");
        rest[open + 1..close]
            .split(',')
            .map(|w| w.trim().trim_matches('`').to_string())
            .collect()
    }

    #[test]
    fn commands_are_documented() {
        let commands = commands();
        assert!(commands.iter().any(|c| c == "paper"), "{commands:?}");
        let lib = include_str!("lib.rs");
        assert_eq!(
            listed(lib, "//! - "),
            commands,
            "the command list in src/lib.rs's docs"
        );
        let readme = include_str!("../README.md");
        assert_eq!(
            named_after(readme, "the binary `crane-dobc-fmu`"),
            commands,
            "the README's layout row for src/"
        );
        let table: Vec<String> = readme
            .lines()
            .filter_map(|l| l.strip_prefix("| `crane-dobc-fmu "))
            .filter_map(|l| l.split([' ', '`']).next())
            .map(str::to_string)
            .collect();
        assert_eq!(table, commands, "the README's command table");
        let own = include_str!("main.rs");
        let doc: String = own
            .lines()
            .take_while(|l| l.starts_with("//!"))
            .collect::<Vec<_>>()
            .join(" ");
        for c in &commands {
            assert!(
                doc.contains(&format!("(`{c}`)")),
                "src/main.rs's docs do not name `{c}`"
            );
        }
    }

    #[test]
    fn the_help_names_both_interfaces() {
        let about = Cli::command()
            .get_about()
            .map(|a| a.to_string())
            .unwrap_or_default();
        assert!(
            about.contains("Co-Simulation") && about.contains("Model Exchange"),
            "{about}"
        );
    }

    /// Options whose value is a name, a path or a text: a leading `-` there is more likely a
    /// forgotten value than a value, so clap keeps refusing it.
    const TEXT: [&str; 17] = [
        "interface",
        "experiments",
        "junit",
        "config",
        "scenario",
        "set",
        "coupling",
        "controller_fmu",
        "plant_fmu",
        "out",
        "name",
        "grid",
        "random",
        "x",
        "y",
        "scenarios",
        "free",
    ];

    #[test]
    fn every_numeric_option_takes_a_negative_value() {
        let cmd = Cli::command();
        let mut checked = 0;
        for sub in cmd.get_subcommands() {
            for arg in sub.get_arguments() {
                let id = arg.get_id().as_str();
                if !arg.get_action().takes_values() || arg.is_positional() || TEXT.contains(&id) {
                    continue;
                }
                let long = format!("--{}", arg.get_long().expect("options are long"));
                for v in ["-5", "-0.001", "-1e-3", "-.5", "-inf"] {
                    let mut argv = vec!["crane-dobc-fmu", sub.get_name(), &long, v];
                    if sub.get_name() == "envelope" {
                        argv.extend(["--x", "m=1,2", "--y", "l=1,2"]);
                    }
                    if let Err(e) = Cli::try_parse_from(&argv) {
                        assert!(
                            !matches!(e.kind(), ErrorKind::UnknownArgument),
                            "{argv:?}: {e}"
                        );
                    }
                }
                checked += 1;
            }
        }
        // every command's numeric options were seen (paper 1, runs 8 each, ...)
        assert!(checked >= 36, "{checked}");
        // a negative value reaches the value, not clap's "unexpected argument"
        let cli = Cli::try_parse_from(["crane-dobc-fmu", "simulate", "--pd", "-5", "--h", "-1e-3"])
            .expect("negative values parse");
        match cli.command {
            super::Command::Simulate(a) => {
                assert_eq!(
                    (a.run.options.0.p_d, a.run.options.0.h),
                    (Some(-5.0), Some(-1e-3))
                );
            }
            _ => unreachable!(),
        }
    }
}
