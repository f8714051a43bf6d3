//! A writing in a recording: each character's box on the paper, labelled with its glyph, and
//! each part's path split into what the pen writes and the pen-up moves between (issue 39).
//!
//! | entity | archetype |
//! |---|---|
//! | `paper/writing/boxes/char_{index}` | `LineStrips2D`: the box, closed, labelled with the glyph |
//! | `paper/writing/part_{k}/strokes` | `LineStrips2D`: the pen-down runs of part k |
//! | `paper/writing/part_{k}/moves` | `LineStrips2D` (grey): the pen-up moves of part k |

use lfd::Trajectory;
use lfd::writing::{PlacedCharacter, WRITING_FORMAT};
use rerun::{LineStrips2D, RecordingStream};
use serde::Deserialize;

use crate::ViewerError;

/// A writing as `quill write` writes it (`quill.writing/1`) or `POST /v1/writings` answers
/// it: its parts and where each character went. Other fields are passed over.
#[derive(Debug, Deserialize)]
pub struct WritingDocument {
    /// `quill.writing/1` from `quill write`; the server's answer has none.
    #[serde(default)]
    pub format: Option<String>,
    /// The trajectories, in writing order.
    pub parts: Vec<Trajectory>,
    /// Every written character with its box.
    pub characters: Vec<PlacedCharacter>,
}

impl WritingDocument {
    /// Reads a writing document; `None` when `text` is JSON of another kind (a skill), an
    /// error when it claims to be a writing and is not a sound one.
    pub fn from_json(text: &str) -> Result<Option<WritingDocument>, ViewerError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ViewerError::Input(format!("not JSON: {e}")))?;
        let claims = value["format"] == WRITING_FORMAT
            || (value.get("parts").is_some() && value.get("characters").is_some());
        if !claims {
            return Ok(None);
        }
        let document: WritingDocument = serde_json::from_value(value)
            .map_err(|e| ViewerError::Input(format!("not a writing ({WRITING_FORMAT}): {e}")))?;
        for (k, part) in document.parts.iter().enumerate() {
            part.validate()
                .map_err(|e| ViewerError::Input(format!("part {k}: {e}")))?;
        }
        Ok(Some(document))
    }
}

/// What [`log_writing`] logged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WritingSummary {
    /// Character boxes.
    pub boxes: usize,
    /// Pen-down runs over all parts.
    pub strokes: usize,
    /// Pen-up moves over all parts.
    pub moves: usize,
}

const BOX_COLOR: u32 = 0x4A90D9FF;
const STROKE_COLOR: u32 = 0x202020FF;
const MOVE_COLOR: u32 = 0xB0B0B0FF;

/// The runs of `part` where the pen is `down` (or up), each with the sample on either side
/// so that strokes and moves meet.
fn runs(part: &Trajectory, down: bool) -> Vec<Vec<[f32; 2]>> {
    let mut out: Vec<Vec<[f32; 2]>> = Vec::new();
    let n = part.t.len();
    let mut i = 0;
    while i < n {
        if part.pen_down[i] != down {
            i += 1;
            continue;
        }
        let start = i.saturating_sub(usize::from(!down));
        while i < n && part.pen_down[i] == down {
            i += 1;
        }
        let end = if down { i } else { (i + 1).min(n) };
        let run: Vec<[f32; 2]> = (start..end)
            .map(|j| [part.p[j][0] as f32, part.p[j][1] as f32])
            .collect();
        if run.len() >= 2 {
            out.push(run);
        }
    }
    out
}

/// Logs a writing's boxes, strokes and moves (static, on the paper).
pub fn log_writing(
    rec: &RecordingStream,
    writing: &WritingDocument,
) -> Result<WritingSummary, ViewerError> {
    let mut summary = WritingSummary::default();
    for c in &writing.characters {
        let [x0, y0] = c.box_min.map(|v| v as f32);
        let [x1, y1] = c.box_max.map(|v| v as f32);
        rec.log_static(
            format!("paper/writing/boxes/char_{}", c.index),
            &LineStrips2D::new([[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]])
                .with_colors([BOX_COLOR])
                .with_radii([0.0002])
                .with_labels([c.glyph.to_string()]),
        )?;
        summary.boxes += 1;
    }
    for (k, part) in writing.parts.iter().enumerate() {
        for (down, name, color, radius) in [
            (true, "strokes", STROKE_COLOR, 0.0006f32),
            (false, "moves", MOVE_COLOR, 0.0002),
        ] {
            let strips = runs(part, down);
            if strips.is_empty() {
                continue;
            }
            if down {
                summary.strokes += strips.len();
            } else {
                summary.moves += strips.len();
            }
            rec.log_static(
                format!("paper/writing/part_{k}/{name}"),
                &LineStrips2D::new(strips)
                    .with_colors([color])
                    .with_radii([radius]),
            )?;
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(pen: &[bool]) -> Trajectory {
        Trajectory {
            format: quill_wire::TRAJECTORY_FORMAT.into(),
            skill: String::new(),
            rollout: String::new(),
            frame: "paper".into(),
            t: (0..pen.len()).map(|i| i as f64).collect(),
            p: (0..pen.len()).map(|i| vec![i as f64, 0.0]).collect(),
            pen_down: pen.to_vec(),
            writing: None,
            continues: None,
        }
    }

    #[test]
    fn strokes_and_moves_split_where_the_pen_lifts_and_meet_there() {
        let p = part(&[true, true, false, false, true, true, true]);
        let strokes = runs(&p, true);
        let moves = runs(&p, false);
        assert_eq!(
            strokes,
            vec![
                vec![[0.0, 0.0], [1.0, 0.0]],
                vec![[4.0, 0.0], [5.0, 0.0], [6.0, 0.0]]
            ]
        );
        assert_eq!(
            moves,
            vec![vec![[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]]]
        );
    }

    #[test]
    fn a_skill_is_no_writing_and_a_broken_writing_says_so() {
        assert!(
            WritingDocument::from_json(r#"{"format": "quill.skill/1"}"#)
                .unwrap()
                .is_none()
        );
        let broken = r#"{"format": "quill.writing/1", "parts": 3, "characters": []}"#;
        let error = WritingDocument::from_json(broken).unwrap_err().to_string();
        assert!(error.contains("not a writing"), "{error}");
    }
}
