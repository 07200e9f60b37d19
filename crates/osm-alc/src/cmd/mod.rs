//! One module per subcommand; each owns its `Args` and `run`: parse → call
//! `mission_engine` (or a library) → print.

pub mod bench;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod front_end;
pub mod graph;
pub mod guide;
pub mod map_args;
pub mod node;
pub mod pgo;
pub mod plan;
pub mod predictive;
pub mod route;
pub mod simulate;
pub mod terrain;

use mission_engine::StartNode;
use std::io::Write as _;

/// How a command prints its figures.
#[derive(Debug, Clone, Copy)]
pub struct Output {
    /// Print one JSON object on stdout instead of the human summary.
    pub json: bool,
}

impl Output {
    /// Print `value` as pretty JSON when `--json` is set, otherwise print `human()`. A closed
    /// stdout or a full disk is an error (exit 1 with a message), never a panic.
    pub fn emit<T: serde::Serialize>(
        &self,
        value: &T,
        human: impl FnOnce() -> String,
    ) -> anyhow::Result<()> {
        let text = if self.json {
            mission_engine::output::to_json(value)?
        } else {
            human()
        };
        print_stdout(&text)
    }
}

/// Write `text` and a newline to stdout and flush, reporting a failure as an error.
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")
        .and_then(|()| out.flush())
        .map_err(|source| mission_engine::Error::Write {
            path: "standard output".into(),
            source,
        })?;
    Ok(())
}

/// `--start` / `--start-near` as a start node.
pub fn start_node(start: &str, near: Option<&str>) -> mission_engine::Result<StartNode> {
    match near {
        Some(n) => StartNode::near(n),
        None => start.parse(),
    }
}

/// A progress bar over `total` missions (hidden with `--json`), shared by `experiment` and
/// `predictive`.
pub fn missions_bar(total: u64, json: bool) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(total);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} missions ({eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    if json {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    pb
}

/// Exit code of an error: 130 interrupted, 2 bad input, 3 numerical failure, 1 anything else
/// ([`mission_engine::error::exit_code_of_chain`]).
pub fn exit_code(e: &anyhow::Error) -> u8 {
    mission_engine::error::exit_code_of_chain(e.chain())
}
