//! The RFC 9457 problem document: every error the HTTP API answers, a failed job's reason
//! when its demonstrations disagree, and a Zenoh queryable's error reply.

use serde::{Deserialize, Serialize};

/// An RFC 9457 problem: every error the API answers, as `application/problem+json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Problem {
    /// A URI naming the kind of problem.
    #[serde(rename = "type")]
    pub kind: String,
    /// Short summary of the kind.
    pub title: String,
    /// HTTP status.
    pub status: u16,
    /// What exactly is wrong, and where.
    pub detail: String,
    /// A writing's characters that have no learned skill, every one, in the text's order
    /// (an extension member, present only on that 422).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_glyphs: Vec<String>,
    /// A job whose demonstrations disagree: the groups of demonstrations (indices in
    /// upload order) that are one motion each (an extension member, only on that problem).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<Vec<usize>>,
}
