//! The writings this server composed (`POST /v1/writings`): what each one wrote where, and
//! which rollout id each of its parts was sent under, so that `GET /v1/writings/{id}` can say
//! which part the robot is writing from the outcomes its bridge reports. Writings are kept in
//! memory, like rollouts (a writing is recomputed from its text in milliseconds), the latest
//! [`MAX_WRITINGS`] of them.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;

use lfd::writing::PlacedCharacter;

/// The most writings remembered; the oldest is forgotten first.
pub const MAX_WRITINGS: usize = 1024;

/// One part of a writing as it was sent.
#[derive(Debug, Clone, PartialEq)]
pub struct SentPart {
    /// The rollout id the part's trajectory carries (its status events name it).
    pub rollout: String,
    /// Its samples.
    pub samples: usize,
    /// First to last sample, s.
    pub duration_s: f64,
}

/// A composed writing.
#[derive(Debug, Clone, PartialEq)]
pub struct Writing {
    /// Identifier.
    pub id: String,
    /// The text as given.
    pub text: String,
    /// The robot it was sent to, if any.
    pub robot: Option<String>,
    /// When it was composed (ms since the Unix epoch).
    pub created_ms: i64,
    /// Its parts, in writing order.
    pub parts: Vec<SentPart>,
    /// Every written character with its box and its part.
    pub characters: Vec<PlacedCharacter>,
    /// The skill each glyph was written with.
    pub skills: Vec<(char, String)>,
}

/// The writings, by id, oldest first for eviction.
#[derive(Debug, Default)]
pub struct Writings {
    inner: Mutex<(HashMap<String, Writing>, VecDeque<String>)>,
}

impl Writings {
    /// Remembers `writing`, forgetting the oldest beyond [`MAX_WRITINGS`].
    pub fn insert(&self, writing: Writing) {
        let Ok(mut guard) = self.inner.lock() else {
            return;
        };
        let (by_id, order) = &mut *guard;
        while order.len() >= MAX_WRITINGS {
            if let Some(oldest) = order.pop_front() {
                by_id.remove(&oldest);
            }
        }
        order.push_back(writing.id.clone());
        by_id.insert(writing.id.clone(), writing);
    }

    /// The writing `id`, unless it was never composed here or has been forgotten.
    pub fn get(&self, id: &str) -> Option<Writing> {
        self.inner.lock().ok()?.0.get(id).cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn writing(id: usize) -> Writing {
        Writing {
            id: id.to_string(),
            text: "永".into(),
            robot: None,
            created_ms: 0,
            parts: Vec::new(),
            characters: Vec::new(),
            skills: Vec::new(),
        }
    }

    #[test]
    fn the_oldest_writing_is_forgotten_past_the_limit() {
        let writings = Writings::default();
        for id in 0..=MAX_WRITINGS {
            writings.insert(writing(id));
        }
        assert!(writings.get("0").is_none());
        assert!(writings.get("1").is_some());
        assert_eq!(
            writings.get(&MAX_WRITINGS.to_string()),
            Some(writing(MAX_WRITINGS))
        );
    }
}
