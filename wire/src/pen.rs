//! The pen tip relative to the paper, as the simulator publishes it on
//! `{prefix}/robots/{robot}/pen`.

use serde::{Deserialize, Serialize};

/// Where the pen tip is, relative to the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PenSample {
    /// Time, s since the Unix epoch.
    pub stamp: f64,
    /// Position on the paper, m.
    pub xy: [f64; 2],
    /// Height above the paper, m.
    pub height_m: f64,
    /// Whether the pen touches the paper.
    pub down: bool,
}
