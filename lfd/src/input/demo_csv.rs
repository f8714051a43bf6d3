//! The CSV form of a demonstration set (architecture.md §1): header `demo,stroke,t,x,y`
//! (position columns `x,y,z` or `p0,p1,...`), one sample per row.

use crate::error::DemoError;
use crate::input::demo::{Demo, DemoSet, Limits, Reading, StrokeRules};
use quill_wire::demo::{Positions, StrokeUpload};

// Here rather than in `demo`, so that the set's module does not import its CSV reader and
// the reader it in turn.
impl DemoSet {
    /// Parses a CSV demonstration set: header `demo,stroke,t,x,y` (more position columns
    /// allowed: `z`, or `p0,p1,...`), one sample per row, rows of a stroke in time order.
    pub fn from_csv(name: &str, text: &str) -> Result<Self, DemoError> {
        Self::from_csv_with_limits(name, text, &Limits::default())
    }

    /// Like [`DemoSet::from_csv`] with explicit limits.
    pub fn from_csv_with_limits(
        name: &str,
        text: &str,
        limits: &Limits,
    ) -> Result<Self, DemoError> {
        parse(name, text, limits)
    }
}

/// Parses and validates a CSV demonstration set.
pub(crate) fn parse(name: &str, text: &str, limits: &Limits) -> Result<DemoSet, DemoError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or(DemoError::Csv {
        line: 1,
        message: "no header; expected `demo,stroke,t,x,y`".into(),
    })?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let position_columns = check_header(header_line, &columns)?;
    let width = columns.len();

    // Demos in order of first appearance; strokes by their integer index.
    let mut demo_labels: Vec<String> = Vec::new();
    let mut demos: Vec<Vec<(usize, StrokeUpload)>> = Vec::new();
    let mut rows = 0usize;
    for (line, text) in lines {
        rows += 1;
        if rows > limits.max_total_samples {
            return Err(DemoError::TooLarge {
                what: "rows in the CSV".into(),
                limit: limits.max_total_samples,
                found: rows,
            });
        }
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != width {
            return Err(DemoError::Csv {
                line,
                message: format!("{} fields, the header has {width}", fields.len()),
            });
        }
        let demo_index = match demo_labels.iter().position(|l| l == fields[0]) {
            Some(i) => i,
            None => {
                if demo_labels.len() >= limits.max_demos {
                    return Err(DemoError::TooLarge {
                        what: "demos in the set".into(),
                        limit: limits.max_demos,
                        found: demo_labels.len() + 1,
                    });
                }
                demo_labels.push(fields[0].to_string());
                demos.push(Vec::new());
                demo_labels.len() - 1
            }
        };
        let stroke: usize = fields[1].parse().map_err(|_| DemoError::Csv {
            line,
            message: format!("stroke `{}` is not a non-negative whole number", fields[1]),
        })?;
        if stroke >= limits.max_strokes {
            return Err(DemoError::TooLarge {
                what: format!("stroke index at line {line}"),
                limit: limits.max_strokes - 1,
                found: stroke,
            });
        }
        let t = parse_number(line, "t", fields[2])?;
        let mut point = Vec::with_capacity(position_columns);
        for (c, field) in fields[3..].iter().enumerate() {
            point.push(parse_number(line, columns[3 + c], field)?);
        }
        let strokes = &mut demos[demo_index];
        let slot = match strokes.iter().position(|(k, _)| *k == stroke) {
            Some(s) => s,
            None => {
                strokes.push((
                    stroke,
                    StrokeUpload {
                        t: Vec::new(),
                        p: Positions::default(),
                        pressure: Vec::new(),
                    },
                ));
                strokes.len() - 1
            }
        };
        strokes[slot].1.t.push(t);
        strokes[slot].1.p.push(&point);
    }
    if demos.is_empty() {
        return Err(DemoError::NoDemos);
    }
    let mut reading = Reading::new(limits);
    let mut validated = Vec::with_capacity(demos.len());
    for (i, mut strokes) in demos.into_iter().enumerate() {
        strokes.sort_by_key(|(k, _)| *k);
        for (expected, (k, _)) in strokes.iter().enumerate() {
            if *k != expected {
                return Err(DemoError::Csv {
                    line: header_line,
                    message: format!(
                        "demo `{}` has stroke {k} but no stroke {expected}; strokes are numbered 0, 1, 2, ...",
                        demo_labels[i]
                    ),
                });
            }
        }
        let mut out = Vec::with_capacity(strokes.len());
        for (k, raw) in strokes {
            out.push(raw.validate(&format!("demos[{i}].strokes[{k}]"), &mut reading)?);
        }
        validated.push(Demo { strokes: out });
    }
    let set = DemoSet {
        name: name.to_string(),
        units: "m".into(),
        demos: validated,
    };
    set.check_consistency(limits)?;
    Ok(set)
}

fn check_header(line: usize, columns: &[&str]) -> Result<usize, DemoError> {
    let bad = |message: String| DemoError::Csv { line, message };
    if columns.len() < 4 || columns[0] != "demo" || columns[1] != "stroke" || columns[2] != "t" {
        return Err(bad(format!(
            "header `{}` must start with `demo,stroke,t` followed by position columns (`x,y[,z]` or `p0,p1,...`)",
            columns.join(",")
        )));
    }
    let positions = &columns[3..];
    let xyz = ["x", "y", "z"];
    let named = positions.len() <= 3 && positions.iter().zip(xyz).all(|(c, n)| *c == n);
    let numbered = positions
        .iter()
        .enumerate()
        .all(|(i, c)| *c == format!("p{i}"));
    if !named && !numbered {
        return Err(bad(format!(
            "position columns `{}` must be `x,y[,z]` or `p0,p1,...`",
            positions.join(",")
        )));
    }
    Ok(positions.len())
}

fn parse_number(line: usize, column: &str, field: &str) -> Result<f64, DemoError> {
    let value: f64 = field.parse().map_err(|_| DemoError::Csv {
        line,
        message: format!("column `{column}`: `{field}` is not a number"),
    })?;
    if !value.is_finite() {
        return Err(DemoError::Csv {
            line,
            message: format!("column `{column}`: value {field} is not finite"),
        });
    }
    Ok(value)
}
