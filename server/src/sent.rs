//! The rollouts this server sent to robots, with what they were rolled out from (the skill
//! as learned then, the request, the changes since), so that `continue: {rollout, t}` can
//! roll the DMP on from the state the running rollout has at `t`. Kept in memory, like the
//! writings, the latest [`MAX_SENT`] of them: a server restarted since cannot continue a
//! rollout it sent before.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};

use lfd::{RolloutRequest, Skill};

/// The most rollouts remembered; the oldest is forgotten first.
pub const MAX_SENT: usize = 256;

/// A rollout as it was sent.
#[derive(Debug, Clone)]
pub struct SentRollout {
    /// The skill's id.
    pub skill_id: String,
    /// The model it was rolled out from (a newer one learned since does not change it).
    pub skill: Arc<Skill>,
    /// The robot it went to.
    pub robot: String,
    /// The request it was rolled out with (`robot` and `continue` left out).
    pub request: RolloutRequest,
    /// The continuations sent since: from when (s on its clock), with which request.
    pub changes: Vec<(f64, RolloutRequest)>,
}

/// The rollouts sent, by id, oldest first for eviction.
#[derive(Debug, Default)]
pub struct SentRollouts {
    inner: Mutex<(HashMap<String, SentRollout>, VecDeque<String>)>,
}

impl SentRollouts {
    /// Remembers `rollout` under `id`, forgetting the oldest beyond [`MAX_SENT`].
    pub fn insert(&self, id: &str, rollout: SentRollout) {
        let Ok(mut guard) = self.inner.lock() else {
            return;
        };
        let (by_id, order) = &mut *guard;
        while order.len() >= MAX_SENT {
            if let Some(oldest) = order.pop_front() {
                by_id.remove(&oldest);
            }
        }
        order.push_back(id.to_string());
        by_id.insert(id.to_string(), rollout);
    }

    /// The rollout sent under `id`, if remembered.
    pub fn get(&self, id: &str) -> Option<SentRollout> {
        self.inner.lock().ok()?.0.get(id).cloned()
    }

    /// Notes a continuation of `id` sent: from `at_s`, with `request`.
    pub fn changed(&self, id: &str, at_s: f64, request: RolloutRequest) {
        if let Ok(mut guard) = self.inner.lock()
            && let Some(sent) = guard.0.get_mut(id)
        {
            sent.changes.push((at_s, request));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skill() -> Arc<Skill> {
        let demos = lfd::DemoSet::from_json(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../data/u53e3_n3.json"
            ))
            .unwrap(),
        )
        .unwrap();
        Arc::new(lfd::learn(&demos, &lfd::LearnConfig::default()).unwrap())
    }

    #[test]
    fn the_oldest_rollout_is_forgotten_and_changes_are_kept_in_order() {
        let sent = SentRollouts::default();
        let skill = skill();
        for i in 0..=MAX_SENT {
            sent.insert(
                &format!("r{i}"),
                SentRollout {
                    skill_id: "s".into(),
                    skill: Arc::clone(&skill),
                    robot: "baxter-left".into(),
                    request: RolloutRequest::default(),
                    changes: Vec::new(),
                },
            );
        }
        assert!(sent.get("r0").is_none());
        let last = format!("r{MAX_SENT}");
        sent.changed(&last, 1.0, RolloutRequest::default());
        sent.changed(&last, 2.0, RolloutRequest::default());
        let kept = sent.get(&last).unwrap();
        assert_eq!(
            kept.changes.iter().map(|c| c.0).collect::<Vec<_>>(),
            [1.0, 2.0]
        );
    }
}
