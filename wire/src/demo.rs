//! A demonstration upload (architecture.md §1): the JSON a client, a tablet or
//! `quill-bridge teach` sends to `POST /v1/skills/{id}/demos` (or the `demos` queryable),
//! defined once. These are the shapes only; `lfd::demo` validates them (time strictly
//! increasing, one dimension throughout, the size limits) and names the place of every fault.
//!
//! Unknown fields (`pen_up`, `meta`, `reference`, ...) are ignored, so that recordings that
//! carry more than Quill reads can be uploaded as they are.

use serde::{Deserialize, Serialize};

/// What `POST /v1/skills/{id}/demos` takes, and what a file holds (`data/*.json`): a set `{"demos": [...]}` or one demonstration
/// `{"strokes": [...]}`, told apart by its keys in one parse (so that an error names its
/// place in either shape). `demos` wins when both are given.
#[derive(Debug, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Upload {
    /// The skill's name (a set's, informational).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The positions' units (`m`, the only one Quill learns in).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    /// The sample rate (Hz, above 0 and at most 10⁶) of strokes recorded without time
    /// stamps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// A set: at least one demonstration, each with the same number of strokes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub demos: Option<Vec<DemoUpload>>,
    /// One demonstration: its strokes in writing order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub strokes: Option<Vec<StrokeUpload>>,
}

/// One demonstration: `{"strokes": [...]}`.
#[derive(Debug, Default, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DemoUpload {
    /// The sample rate (Hz) of this demo's untimed strokes (over the set's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// At least one stroke, in writing order.
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub strokes: Vec<StrokeUpload>,
}

/// One pen-down stroke: at least 8 samples.
#[derive(Debug, Default, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StrokeUpload {
    /// Sample times, s, strictly increasing. Empty (or absent) when the recording has no
    /// time stamps: a `rate_hz` then stands for them.
    #[serde(default)]
    pub t: Vec<f64>,
    /// Positions, m, one array per sample, all of one dimension (`xy` is accepted as an
    /// alias).
    #[serde(alias = "xy")]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<f64>>, min_items = 8))]
    pub p: Positions,
    /// The pen's pressure per sample (0 to 1), where the device gives it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pressure: Vec<f64>,
}

impl StrokeUpload {
    /// A timed stroke on the paper: times (s) and 2-D positions (m).
    pub fn planar(t: Vec<f64>, p: &[[f64; 2]]) -> Self {
        StrokeUpload {
            t,
            p: Positions::from_rows(p.iter().map(<[f64; 2]>::as_slice)),
            pressure: Vec::new(),
        }
    }
}

/// A stroke's positions, an array of arrays in JSON: every row's values end to end, and each
/// row's length (which the validation checks against the set's dimension, naming the row at
/// fault). Read into one buffer instead of a vector per sample: the allocations of those
/// vectors, and their frees, were most of the time to read a demonstration set.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Positions {
    values: Vec<f64>,
    lengths: Vec<usize>,
}

impl Positions {
    /// Positions from rows of values.
    pub fn from_rows<'a>(rows: impl IntoIterator<Item = &'a [f64]>) -> Self {
        let mut positions = Positions::default();
        for row in rows {
            positions.push(row);
        }
        positions
    }

    /// Appends a row.
    pub fn push(&mut self, row: &[f64]) {
        self.values.extend_from_slice(row);
        self.lengths.push(row.len());
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.lengths.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.lengths.is_empty()
    }

    /// The rows, in order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        let mut rest = &self.values[..];
        self.lengths.iter().map(move |&n| {
            let (row, after) = rest.split_at(n);
            rest = after;
            row
        })
    }

    /// Every row's values end to end (row-major when the rows are of one length).
    pub fn into_values(self) -> Vec<f64> {
        self.values
    }
}

impl Serialize for Positions {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = serializer.serialize_seq(Some(self.len()))?;
        for row in self.rows() {
            seq.serialize_element(row)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for Positions {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        /// Reads the array of rows.
        struct Rows;
        /// Reads one row onto the end of `values`, giving its length.
        struct Row<'a>(&'a mut Vec<f64>);

        impl<'de> serde::de::Visitor<'de> for Rows {
            type Value = Positions;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Positions, A::Error> {
                let mut positions = Positions::default();
                while let Some(n) = seq.next_element_seed(Row(&mut positions.values))? {
                    positions.lengths.push(n);
                }
                Ok(positions)
            }
        }
        impl<'de> serde::de::DeserializeSeed<'de> for Row<'_> {
            type Value = usize;
            fn deserialize<D: serde::Deserializer<'de>>(
                self,
                deserializer: D,
            ) -> Result<usize, D::Error> {
                deserializer.deserialize_seq(self)
            }
        }
        impl<'de> serde::de::Visitor<'de> for Row<'_> {
            type Value = usize;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<usize, A::Error> {
                let before = self.0.len();
                while let Some(x) = seq.next_element::<f64>()? {
                    self.0.push(x);
                }
                Ok(self.0.len() - before)
            }
        }
        deserializer.deserialize_seq(Rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_read_rows_of_any_length_and_write_them_back() {
        let text = r#"{"strokes":[{"t":[0,1],"xy":[[1,2],[3]]}],"meta":7}"#;
        let upload: Upload = serde_json::from_str(text).unwrap();
        let stroke = &upload.strokes.as_ref().unwrap()[0];
        let rows: Vec<&[f64]> = stroke.p.rows().collect();
        assert_eq!(rows, [&[1.0, 2.0][..], &[3.0][..]]);
        assert_eq!(
            serde_json::to_string(&upload).unwrap(),
            r#"{"strokes":[{"t":[0.0,1.0],"p":[[1.0,2.0],[3.0]]}]}"#
        );
        assert!(serde_json::from_str::<Upload>(r#"{"strokes":[{"p":[1]}]}"#).is_err());
    }

    #[test]
    fn a_planar_stroke_is_rows_of_two() {
        let stroke = StrokeUpload::planar(vec![0.0, 0.5], &[[0.1, 0.2], [0.3, 0.4]]);
        assert_eq!(stroke.p.len(), 2);
        assert_eq!(stroke.p.clone().into_values(), [0.1, 0.2, 0.3, 0.4]);
    }
}
