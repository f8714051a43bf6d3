//! A change of pace for the running plan, on `{prefix}/robots/{robot}/adjust` (and through
//! `POST /v1/robots/{robot}/adjust`): the rest is re-timed from a little ahead of now on, its
//! path unchanged.

use serde::{Deserialize, Serialize};

use crate::PayloadError;

/// The pace factors an `adjust` takes, against the planned pace.
pub const SPEED_RANGE: std::ops::RangeInclusive<f64> = 0.1..=10.0;

/// What an `adjust` message asks of the running plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Adjust {
    /// The rest's pace as a factor of the planned one (2 = twice as fast, 0.5 = half), 0.1
    /// to 10. The bridge takes the fastest the joints' limits allow at most, and says in its
    /// `adjusted` event what it applied (`splice.pace`).
    pub speed: f64,
}

impl Adjust {
    /// Parses an adjust payload (a few bytes by nature: over 1 KiB is not one).
    pub fn from_payload(bytes: &[u8]) -> Result<Self, PayloadError> {
        if bytes.len() > 1024 {
            return Err(PayloadError(format!(
                "an adjust message is a few bytes, not {}",
                bytes.len()
            )));
        }
        let adjust: Adjust = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not an adjust message: {e}")))?;
        adjust.check()?;
        Ok(adjust)
    }

    /// Checks the factor: finite, 0.1 to 10.
    pub fn check(&self) -> Result<(), PayloadError> {
        if self.speed.is_finite() && SPEED_RANGE.contains(&self.speed) {
            Ok(())
        } else {
            Err(PayloadError(format!(
                "`speed` {} is outside 0.1–10 (a factor of the planned pace)",
                self.speed
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_parse_and_bad_ones_say_why() {
        assert_eq!(Adjust::from_payload(br#"{"speed": 2}"#).unwrap().speed, 2.0);
        for bad in [
            &br#"{"speed": 0}"#[..],
            br#"{"speed": 11}"#,
            br#"{"pace": 1}"#,
            b"[]",
        ] {
            let error = Adjust::from_payload(bad).unwrap_err();
            assert!(
                error.0.contains("speed") || error.0.contains("adjust"),
                "{error}"
            );
        }
    }
}
