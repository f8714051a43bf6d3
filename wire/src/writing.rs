//! Writing text (architecture.md §4, `POST /v1/writings`): where the characters of a text go on
//! the paper (`Layout`), and where each one went (`PlacedCharacter`). `lfd::writing` composes
//! the text; the server, the CLI and the viewer read and write these.

use serde::{Deserialize, Serialize};

/// Which way a text runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Lines left to right, stacked top to bottom.
    #[default]
    Horizontal,
    /// Columns top to bottom, stacked right to left (as Chinese is traditionally written).
    Vertical,
}

/// Where the characters go on the paper (m, paper frame, y up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields, default)]
pub struct Layout {
    /// The first box's corner: its top-left for horizontal text, its top-right for vertical.
    pub origin: [f64; 2],
    /// A character's box: its side (m).
    #[serde(rename = "box")]
    pub box_m: f64,
    /// The gap between neighbouring boxes along a line (m).
    pub spacing: f64,
    /// From one line (or column) to the next (m); at least `box`.
    pub line_height: f64,
    /// The longest a line (or column) may run before the text wraps (m); none: no wrapping.
    pub max_width: Option<f64>,
    /// Lines or columns.
    pub direction: Direction,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            origin: [0.0, 0.0],
            box_m: 0.03,
            spacing: 0.005,
            line_height: 0.04,
            max_width: None,
            direction: Direction::Horizontal,
        }
    }
}

/// One character as it was placed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlacedCharacter {
    /// The character.
    pub glyph: char,
    /// Its position in the text (characters from 0).
    pub index: usize,
    /// The line (or column) it is on, from 0.
    pub line: usize,
    /// Which part (trajectory) it is written in, from 0.
    pub part: usize,
    /// Its box: lower-left corner and upper-right corner (m).
    pub box_min: [f64; 2],
    /// See `box_min`.
    pub box_max: [f64; 2],
    /// When its first sample is written, s from its part's start.
    pub t_start: f64,
    /// When its last sample is written, s from its part's start.
    pub t_end: f64,
}
