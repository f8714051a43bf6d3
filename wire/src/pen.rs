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

impl PenSample {
    /// Parses a pen payload (small by nature: anything over 4 KiB is not a pen sample), with
    /// finite numbers only.
    pub fn from_payload(bytes: &[u8]) -> Option<Self> {
        if bytes.len() > 4 * 1024 {
            return None;
        }
        let sample: PenSample = serde_json::from_slice(bytes).ok()?;
        let finite = sample.stamp.is_finite()
            && sample.xy.iter().all(|x| x.is_finite())
            && sample.height_m.is_finite();
        finite.then_some(sample)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pen_payloads_parse_and_junk_does_not() {
        let sample = PenSample {
            stamp: 1.5,
            xy: [0.01, 0.02],
            height_m: 0.0,
            down: true,
        };
        let text = serde_json::to_vec(&sample).unwrap();
        assert_eq!(PenSample::from_payload(&text), Some(sample));
        assert_eq!(PenSample::from_payload(b"{}"), None);
        assert_eq!(PenSample::from_payload(&vec![b' '; 5000]), None);
    }
}
