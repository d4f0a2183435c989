//! # dispick-eval
//!
//! The dispick benchmark as a library: simulated heaps ([`dispick_sim::Simulation`]) cleared by
//! any [`dispick::core::Policy`], on the paper's protocol (heaps of 10–20 objects), the VGN/GIGA
//! clutter-removal protocol or the isolated-object ceiling ([`Protocol`]); one
//! [`TrialRecord`] per action (`trials.jsonl`), the paper's metrics with 95 % Wilson intervals
//! ([`stats`]), failure causes ([`causes`]), shards, resumption and merge ([`runner`],
//! [`manifest`]), and the experiments of `dispick experiment` ([`protocols`]). PNG plots are
//! behind the `plots` feature.
//!
//! A policy is scored through a factory `Fn(seed) -> P`: heap `i` of a run with base seed `s`
//! is built from [`dispick_sim::heap_seed`]`(s, i)` — the function [`Simulation::new_heap`]
//! uses — and gets a fresh policy made from that seed, so every configuration sees the same
//! heaps and shards reproduce the single run. When the policy is a [`dispick::Picker`], its
//! decision trace (clutter scores, A, k, planning time, reason) goes into the records; any other
//! policy is run through `decide` and `report` only.
//!
//! ```no_run
//! use dispick::{Picker, Variant};
//! use dispick_eval::{Config, HeapSetup, Shard, run, summarise_configs};
//!
//! let configs = vec![Config::new(
//!     "disperse-grasp",
//!     |seed| Picker::variant(Variant::DisperseGrasp, seed).map_err(|e| e.to_string()),
//!     HeapSetup::default(),
//!     50, // grasp attempts
//!     0,  // base seed
//! )];
//! let out = std::path::Path::new("results/mine");
//! run("mine", &configs, Shard::ALL, out, false, 2, |_, _, _| {})?;
//! let heaps = dispick_eval::runner::merge_dirs(&[out.to_path_buf()])?;
//! let summary = summarise_configs("mine", &configs, &heaps, "example")?;
//! println!("GS {:.1} %", 100.0 * summary.configs[0].metrics.gs.value);
//! # Ok::<(), dispick_eval::EvalError>(())
//! ```
//!
//! A heap alone, without files:
//!
//! ```
//! use dispick::{Picker, Variant};
//! use dispick_eval::{HeapLabels, HeapSetup, run_heap};
//!
//! let setup = HeapSetup { objects: Some((2, 2)), resolution: (160, 120), ..HeapSetup::default() };
//! let labels = HeapLabels { experiment: "doc".into(), config: "dg".into(), base_seed: 0, heap: 0 };
//! let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
//! let records = run_heap(&mut picker, &setup, &labels, |_| {})?;
//! assert!(!records.is_empty());
//! assert_eq!(records[0].heap_seed, dispick_sim::heap_seed(0, 0));
//! # Ok::<(), dispick_eval::EvalError>(())
//! ```
//!
//! Not for: real robots (the loop runs on the simulator only), nor a general experiment
//! tracker — it writes plain `trials.jsonl`, `summary.json` and `results.md` files.
//!
//! [`Simulation::new_heap`]: dispick_sim::Simulation::new_heap

pub mod causes;
pub mod episode;
mod error;
pub mod experiment;
pub mod io;
pub mod manifest;
#[cfg(feature = "plots")]
pub mod plots;
pub mod protocols;
pub mod records;
pub mod runner;
pub mod stats;

pub use episode::{HeapLabels, HeapSetup, Protocol, StepView, default_library, removed, run_heap};
pub use error::{EvalError, Result};
pub use experiment::{RunOutcome, RunSpec, merge, run_experiment};
pub use protocols::{Experiment, ParamFile, Summary, summarise, summarise_configs};
pub use records::TrialRecord;
pub use runner::{Config, Shard, run};
pub use stats::{Metrics, Rate, metrics, wilson};
