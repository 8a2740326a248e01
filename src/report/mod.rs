//! Reports: what a run or a command shows a person (terminal tables, plots)
//! and writes for tools (CSV, JSON), always through [`output`] so files are whole.

pub mod comparison;
pub mod convergence;
pub mod html;
pub mod mismatch;
pub mod model_report;
pub mod open_loop_csv;
pub mod output;
pub mod plant_limits;
pub mod plot;
pub mod progress;
pub mod robustness;
pub mod run_plots;
pub mod run_report;

pub use model_report::ModelReport;
