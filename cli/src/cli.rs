//! The command line of `dispick`: the argument parser and the dispatch to the subcommands, in
//! the library so that tests can parse argument lists exactly as the binary does.

use crate::errors::CliError;
use clap::{Parser, Subcommand};

/// Learning-free picking from clutter: decisions on RGB-D frames, clutter maps, the simulator's
/// experiments.
#[derive(Parser, Debug)]
#[command(name = "dispick", version, propagate_version = true)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands. Each returns a JSON document printed on stdout, or a one-line error on stderr.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Decide grasp, push or done on one RGB-D frame.
    Plan(crate::plan::PlanArgs),
    /// Feature Congestion clutter of a colour image.
    Clutter(crate::clutter_cmd::ClutterArgs),
    /// Clear one simulated heap with Disperse+Grasp, a picture per step.
    Demo(crate::demo::DemoArgs),
    /// Run one of the paper's experiments (or the VGN protocol) in the simulator.
    Experiment(crate::experiment::ExperimentArgs),
    /// Merge the folders of sharded experiment runs.
    Merge(crate::experiment::MergeArgs),
    /// Fit the k regression on logged trials.
    FitK(crate::experiment::FitKArgs),
}

/// What a subcommand returns: a JSON document to print, or `None` when it printed its own
/// output.
pub type Outcome = Result<Option<String>, CliError>;

/// Pretty JSON of a document (keys in declaration order for structs).
fn pretty<T: serde::Serialize>(doc: &T) -> Outcome {
    serde_json::to_string_pretty(doc)
        .map(Some)
        .map_err(|e| CliError::option("output", format!("cannot encode the JSON document: {e}")))
}

/// The simulator subcommands report their errors as one line (exit code 2).
fn sim(command: &str, r: Result<serde_json::Value, String>) -> Outcome {
    match r {
        Ok(v) => pretty(&v),
        Err(e) => Err(CliError::option(command, e)),
    }
}

/// Runs a parsed command.
pub fn dispatch(cmd: Command) -> Outcome {
    match cmd {
        Command::Plan(a) => pretty(&crate::plan::run(&a)?),
        Command::Clutter(a) => pretty(&crate::clutter_cmd::run(&a)?),
        Command::Demo(a) => sim("demo", crate::demo::run(&a)),
        Command::Experiment(a) => sim("experiment", crate::experiment::experiment(&a)),
        Command::Merge(a) => sim("merge", crate::experiment::merge(&a)),
        Command::FitK(a) => sim("fit-k", crate::experiment::fit_k(&a)),
    }
}
