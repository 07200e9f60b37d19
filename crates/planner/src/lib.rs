//! Route planning for OSM-guided mapping: the global route search (paper Eq. 5) and the
//! uncertainty-aware re-planner (active loop closure, paper Algorithms 1 and 2).
//!
//! The mission simulator drives a [`Strategy`]: at every keyframe it hands the strategy a
//! [`MissionState`] and follows the [`Decision`]. Strategies never reach back into the
//! simulator; data flows one way.
//!
//! Strategies ([`STRATEGY_NAMES`], built by [`make_strategy`]):
//! * `none` — [`FollowRoute`]: the global route, never re-planned (the paper's "w/o ALC");
//! * `paper` — [`alc::paper::PaperAlc`]: the paper's Algorithm 2 (threshold trigger, D-opt of
//!   the Ω-weighted road-graph Laplacian per metre);
//! * `resistance` — [`alc::resistance::ResistanceAlc`]: ours, scoring revisits by the predicted
//!   drop of the current pose's marginal covariance in the actual SLAM graph, triggered by the
//!   predicted benefit. See `docs/planner.md`;
//! * `gated` — [`alc::gated::GatedAlc`]: ours, a detour only when its predicted saving of the
//!   mission's mean online error per extra metre passes a gate (whole-mission prediction,
//!   loop-closure chance learned from the robot's own revisits); `gated-nogate` (the ablation:
//!   the paper's trigger instead of the gate) and `gated-model` (closure chance from the
//!   detector model) are its variants.
#![warn(missing_docs)]

pub mod alc;
pub mod global;
pub mod strategy;
use arcroute::{EdgeIx, NodeIx};
pub use strategy::{
    Decision, DetectorModel, FollowRoute, MissionState, PlaceClosures, ReplanRecord, SlamView,
    Strategy,
};

/// Names accepted by [`make_strategy`], in the order reports show them.
pub const STRATEGY_NAMES: &[&str] = &[
    "none",
    "paper",
    "resistance",
    "gated",
    "gated-nogate",
    "gated-model",
];

/// Build a strategy by its command-line name, with its default parameters.
pub fn make_strategy(name: &str) -> Result<Box<dyn Strategy>> {
    match name {
        "none" => Ok(Box::new(FollowRoute)),
        "paper" => Ok(Box::new(alc::paper::PaperAlc::default())),
        "resistance" => Ok(Box::new(alc::resistance::ResistanceAlc::default())),
        other => match alc::gated::by_name(other) {
            Some(s) => Ok(Box::new(s)),
            None => Err(Error::UnknownStrategy { name: other.into() }),
        },
    }
}

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// From the route algorithms (Chinese and Rural Postman, shortest paths, route joins).
    #[error(transparent)]
    Arcroute(#[from] arcroute::Error),
    /// From the pose-graph reliability computation (a factorisation that failed is a
    /// numerical failure).
    #[error(transparent)]
    Reliability(#[from] reliability::Error),
    /// A strategy parameter out of its range.
    #[error("{strategy}: {name} = {value} is out of range (need {need})")]
    BadParameter {
        /// The strategy (or `"global search"`).
        strategy: &'static str,
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range.
        need: &'static str,
    },
    /// A strategy name that no strategy has.
    #[error("unknown strategy `{name}` (known: {})", STRATEGY_NAMES.join(", "))]
    UnknownStrategy {
        /// The name given.
        name: String,
    },
    /// A global-search name that no search has.
    #[error("unknown search `{name}` (known: random, local)")]
    UnknownSearch {
        /// The name given.
        name: String,
    },
    /// A per-edge or per-node slice of the mission state whose length does not match the
    /// graph.
    #[error("mission state: {field} has {len} entries for {expected} {per}")]
    StateLength {
        /// The field (`"explored"`, `"keyframe_at_node"`).
        field: &'static str,
        /// Its length.
        len: usize,
        /// The number of edges or nodes of the graph.
        expected: usize,
        /// `"edges"` or `"nodes"`.
        per: &'static str,
    },
    /// A node of the mission state outside the graph.
    #[error("mission state: {what} node {node} out of range (graph has {nodes} nodes)")]
    StateNode {
        /// `"next"`, `"end"` or `"target"`.
        what: &'static str,
        /// The node.
        node: NodeIx,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// The traversed route of the mission state does not end at its next node.
    #[error("mission state: traversed route ends at {last:?}, not at next node {next_node}")]
    StateTraversedEnd {
        /// The traversed route's last node (`None` when it has none).
        last: Option<NodeIx>,
        /// The mission state's next node.
        next_node: NodeIx,
    },
    /// A route of the mission state with a step outside the graph.
    #[error(
        "mission state: {route} route step {step} names edge {edge}, the graph has {edges} edges"
    )]
    StateEdge {
        /// `"traversed"` or `"remaining"`.
        route: &'static str,
        /// Position of the step.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// Number of edges of the graph.
        edges: usize,
    },
    /// The failure of a [`Strategy`] implemented outside this crate (this crate's own
    /// strategies never use it). Classified as [`alc_types::ErrorClass::Other`].
    #[error(transparent)]
    External(Box<dyn std::error::Error + Send + Sync>),
}

impl Error {
    /// An [`Error::External`] from any error (or message) of a strategy implemented
    /// elsewhere.
    pub fn external(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Error::External(e.into())
    }
}

impl alc_types::Classify for Error {
    /// The class of the wrapped library error; parameters, names and an inconsistent
    /// mission state are bad input; an external strategy's failure is other.
    fn class(&self) -> alc_types::ErrorClass {
        match self {
            Error::Arcroute(e) => e.class(),
            Error::Reliability(e) => e.class(),
            Error::External(_) => alc_types::ErrorClass::Other,
            _ => alc_types::ErrorClass::BadInput,
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use alc_types::{Classify, ErrorClass};

    #[test]
    fn a_bad_parameter_is_bad_input() {
        let p = alc::paper::PaperParams {
            rearm_ratio: 1.5,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert!(
            matches!(
                e,
                Error::BadParameter {
                    strategy: "paper",
                    name: "rearm_ratio",
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
        // Ω's own parameters come through as reliability's variant, not as a string.
        let mut p = alc::paper::PaperParams::default();
        p.omega.alpha = -1.0;
        let e = p.validate().unwrap_err();
        assert!(
            matches!(
                e,
                Error::Reliability(reliability::Error::BadParameter { .. })
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
        let e = make_strategy("nope").err().unwrap();
        assert!(matches!(e, Error::UnknownStrategy { .. }), "{e}");
        assert!(e.to_string().contains("unknown strategy `nope`"), "{e}");
        assert!(e.to_string().contains("gated-model"), "{e}");
        let e = "annealing".parse::<global::SearchKind>().unwrap_err();
        assert!(matches!(e, Error::UnknownSearch { .. }), "{e}");
    }

    #[test]
    fn upstream_classes_pass_through() {
        let e = Error::from(reliability::Error::NotPositiveDefinite { pivot: 2, dim: 5 });
        assert_eq!(e.class(), ErrorClass::Numerical);
        // The message is the upstream one (transparent), not prefixed twice.
        assert!(
            e.to_string().starts_with("Cholesky factorisation failed"),
            "{e}"
        );
        let g = roadgraph::synthetic::grid(2, 2, 10.0);
        let e = global::search(&g, NodeIx(9), &global::GlobalSearchParams::default()).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Arcroute(arcroute::Error::UnknownNode {
                    node: NodeIx(9),
                    ..
                })
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
        assert_eq!(Error::external("custom").class(), ErrorClass::Other);
    }
}
