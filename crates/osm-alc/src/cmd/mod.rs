//! One module per subcommand; each owns its `Args` and `run`.

pub mod bench;
pub mod bench_graph;
pub mod bench_guide;
pub mod bench_mission;
pub mod bench_pgo;
pub mod bench_plan;
pub mod bench_replan;
pub mod bench_route;
pub mod bench_terrain;
pub mod decide;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod graph;
pub mod graph_input;
pub mod guide;
pub mod pgo;
pub mod plan;
pub mod route;
pub mod simulate;
pub mod terrain;

/// How a command prints its figures.
#[derive(Debug, Clone, Copy)]
pub struct Output {
    /// Print one JSON object on stdout instead of the human summary.
    pub json: bool,
}

impl Output {
    /// Print `value` as pretty JSON when `--json` is set, otherwise print `human()`.
    pub fn emit<T: serde::Serialize>(
        &self,
        value: &T,
        human: impl FnOnce() -> String,
    ) -> anyhow::Result<()> {
        if self.json {
            println!("{}", serde_json::to_string_pretty(value)?);
        } else {
            println!("{}", human());
        }
        Ok(())
    }
}

/// Refuse any output that is the same file as an input, and check that every output can be
/// created, before any work (see the `outputs` crate).
pub fn check_outputs<I: AsRef<std::path::Path>, O: AsRef<std::path::Path>>(
    inputs: &[I],
    outs: &[O],
) -> anyhow::Result<()> {
    ::outputs::refuse_same_file(inputs, outs)?;
    for o in outs {
        ::outputs::preflight_file(o.as_ref())?;
    }
    Ok(())
}

/// Marks an error as caused by the user's input (exit code 2).
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for BadInput {}

/// Exit code for an error: 3 for a numerical failure of the pose-graph optimiser (singular
/// system, no convergence, divergence), 2 when the error chain holds an input error (a library
/// error, an I/O error or [`BadInput`]), 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    let numerical = e.chain().any(|c| {
        c.downcast_ref::<::posegraph::Error>()
            .is_some_and(|p| p.is_numerical())
    });
    if numerical {
        return 3;
    }
    let input = e.chain().any(|c| {
        c.is::<BadInput>()
            || c.is::<std::io::Error>()
            || c.is::<::outputs::Error>()
            || c.is::<::roadgraph::Error>()
            || c.is::<::arcroute::Error>()
            || c.is::<::reliability::Error>()
            || c.is::<::planner::Error>()
            || c.is::<::posegraph::Error>()
            || c.is::<::terrain::Error>()
            || c.is::<::guidance::Error>()
            || c.is::<::sim::Error>()
            || c.is::<::trajeval::Error>()
    });
    if input {
        2
    } else {
        1
    }
}
