//! A writing's parts, gathered until every one has arrived and then planned as one: part 0
//! from the arm's posture, each later part from the last posture of the one before, so that
//! the whole text is checked before anything moves and the parts then run back to back. A
//! refusal names the character it is about, from the boxes the parts carry.

use std::time::{Duration, Instant};

use crate::error::Rejection;
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::planning::plan::{JointPlan, PlanSettings, plan};
use crate::planning::trajectory::Trajectory;

/// How long the bridge waits for the rest of a writing after its first part, s: the server
/// publishes the parts one after the other, so they arrive within milliseconds.
pub const PARTS_TIMEOUT: Duration = Duration::from_secs(10);

/// The parts of one writing received so far.
#[derive(Debug)]
pub(crate) struct Assembly {
    writing: String,
    parts: Vec<Option<(String, Trajectory)>>,
    began: Instant,
}

impl Assembly {
    /// Starts gathering the writing of `trajectory`, its part 0 (`id` names it in status
    /// events). A trajectory that is not a writing's first part is refused.
    pub(crate) fn begin(id: String, trajectory: Trajectory) -> Result<Self, Rejection> {
        let Some(part) = trajectory.writing.clone() else {
            return Err(Rejection::Writing("not part of a writing".into()));
        };
        if part.part != 0 {
            return Err(Rejection::Writing(format!(
                "part {} of writing {} arrived before its part 0 (or after it was refused)",
                part.part, part.writing
            )));
        }
        let mut parts = vec![None; part.parts];
        parts[0] = Some((id, trajectory));
        Ok(Assembly {
            writing: part.writing,
            parts,
            began: Instant::now(),
        })
    }

    /// The writing's id.
    pub(crate) fn writing(&self) -> &str {
        &self.writing
    }

    /// Adds a later part; refused when it belongs to another writing, repeats a part, or
    /// counts the parts differently.
    pub(crate) fn add(&mut self, id: String, trajectory: Trajectory) -> Result<(), Rejection> {
        let Some(part) = trajectory.writing.as_ref() else {
            return Err(Rejection::Writing("not part of a writing".into()));
        };
        if part.writing != self.writing || part.parts != self.parts.len() {
            return Err(Rejection::Writing(format!(
                "part {} of {} of writing {} arrived while the {} parts of writing {} are gathered",
                part.part,
                part.parts,
                part.writing,
                self.parts.len(),
                self.writing
            )));
        }
        match self.parts.get_mut(part.part) {
            Some(slot @ None) => {
                *slot = Some((id, trajectory));
                Ok(())
            }
            _ => Err(Rejection::Writing(format!(
                "part {} of writing {} arrived twice",
                part.part, self.writing
            ))),
        }
    }

    /// Whether every part has arrived.
    pub(crate) fn is_complete(&self) -> bool {
        self.parts.iter().all(Option::is_some)
    }

    /// Whether the rest has been awaited for longer than [`PARTS_TIMEOUT`].
    pub(crate) fn is_overdue(&self) -> bool {
        self.began.elapsed() > PARTS_TIMEOUT
    }

    /// The ids of the parts received, in order.
    pub(crate) fn ids(&self) -> Vec<String> {
        self.parts
            .iter()
            .flatten()
            .map(|(id, _)| id.clone())
            .collect()
    }

    /// Why the writing cannot go on: the parts that never came.
    pub(crate) fn missing(&self) -> String {
        let missing: Vec<String> = (0..self.parts.len())
            .filter(|k| self.parts[*k].is_none())
            .map(|k| k.to_string())
            .collect();
        format!(
            "parts {} of the {} of writing {} did not arrive within {} s; nothing moved",
            missing.join(", "),
            self.parts.len(),
            self.writing,
            PARTS_TIMEOUT.as_secs()
        )
    }

    /// The parts, in order, once complete.
    pub(crate) fn into_parts(self) -> Vec<(String, Trajectory)> {
        self.parts.into_iter().flatten().collect()
    }
}

/// Plans every part of a writing: part 0 from `posture`, each later part from the last
/// posture of the plan before it. The first refusal ends it: that part is refused for its
/// own reason (naming the character it is about), and every other part for that one.
pub(crate) fn plan_writing(
    chain: &Chain,
    plane: &PlaneFrame,
    parts: &[(String, Trajectory)],
    posture: &[f64],
    settings: &PlanSettings,
) -> Vec<(String, Result<JointPlan, Rejection>)> {
    let mut plans: Vec<(String, Result<JointPlan, Rejection>)> = Vec::with_capacity(parts.len());
    let mut from = posture.to_vec();
    for (k, (id, trajectory)) in parts.iter().enumerate() {
        match plan(chain, plane, trajectory, &from, settings) {
            Ok(joint_plan) => {
                if let Some(last) = joint_plan.positions.last() {
                    from.clone_from(last);
                }
                plans.push((id.clone(), Ok(joint_plan)));
            }
            Err(rejection) => {
                let reason = about_character(trajectory, &rejection);
                let others = Rejection::Writing(format!(
                    "part {k} of this writing was refused ({reason}); nothing of it moved"
                ));
                let mut out: Vec<(String, Result<JointPlan, Rejection>)> = parts
                    .iter()
                    .map(|(other, _)| (other.clone(), Err(others.clone())))
                    .collect();
                out[k].1 = Err(Rejection::Writing(reason));
                return out;
            }
        }
    }
    plans
}

/// A rejection's text, preceded by the character and its position when the rejection names
/// a point on the paper and the trajectory carries its characters' boxes.
pub(crate) fn about_character(trajectory: &Trajectory, rejection: &Rejection) -> String {
    let character = match (rejection, trajectory.writing.as_ref()) {
        (Rejection::Unreachable { first_point_m, .. }, Some(part)) => {
            part.character_at(first_point_m[0], first_point_m[1])
        }
        _ => None,
    };
    match character {
        Some(c) => format!(
            "character {:?} (position {} of the text, box ({:.3}, {:.3})..({:.3}, {:.3}) m on the paper): {rejection}",
            c.glyph, c.index, c.box_min[0], c.box_min[1], c.box_max[0], c.box_max[1]
        ),
        None => rejection.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quill_wire::{CharacterBox, WritingPart};

    fn part(writing: &str, part: usize, parts: usize) -> Trajectory {
        Trajectory {
            format: quill_wire::TRAJECTORY_FORMAT.into(),
            skill: String::new(),
            rollout: format!("{writing}-{part}"),
            frame: "paper".into(),
            t: vec![0.0, 1.0],
            p: vec![vec![0.0, 0.0], vec![0.01, 0.0]],
            pen_down: vec![true, true],
            writing: Some(WritingPart {
                writing: writing.into(),
                part,
                parts,
                characters: vec![
                    CharacterBox {
                        glyph: "永".into(),
                        index: 0,
                        box_min: [0.0, 0.0],
                        box_max: [0.03, 0.03],
                    },
                    CharacterBox {
                        glyph: "口".into(),
                        index: 2,
                        box_min: [0.07, 0.0],
                        box_max: [0.1, 0.03],
                    },
                ],
            }),
            continues: None,
        }
    }

    #[test]
    fn parts_are_gathered_in_any_order_and_strangers_are_refused() {
        assert!(Assembly::begin("x".into(), part("w", 1, 3)).is_err());
        let mut assembly = Assembly::begin("a".into(), part("w", 0, 3)).unwrap();
        assert!(!assembly.is_complete());
        assembly.add("c".into(), part("w", 2, 3)).unwrap();
        assert!(
            assembly.missing().contains("parts 1 of the 3"),
            "{}",
            assembly.missing()
        );
        let stranger = assembly.add("z".into(), part("v", 1, 3)).unwrap_err();
        assert!(stranger.to_string().contains("writing v"), "{stranger}");
        assert!(assembly.add("d".into(), part("w", 1, 4)).is_err());
        assert!(assembly.add("c2".into(), part("w", 2, 3)).is_err());
        assembly.add("b".into(), part("w", 1, 3)).unwrap();
        assert!(assembly.is_complete());
        assert_eq!(assembly.ids(), ["a", "b", "c"]);
        let ids: Vec<String> = assembly
            .into_parts()
            .into_iter()
            .map(|(id, _)| id)
            .collect();
        assert_eq!(ids, ["a", "b", "c"]);
    }

    #[test]
    fn an_unreachable_point_is_said_of_the_character_whose_box_is_nearest() {
        let rejection = Rejection::Unreachable {
            count: 3,
            points: 100,
            first_index: 40,
            first_point_m: [0.09, 0.05, 0.0],
            detail: "out of reach".into(),
        };
        let text = about_character(&part("w", 0, 1), &rejection);
        assert!(
            text.starts_with("character \"口\" (position 2 of the text"),
            "{text}"
        );
        assert!(text.ends_with(&rejection.to_string()), "{text}");
        let plain = Rejection::Busy("other".into());
        assert_eq!(about_character(&part("w", 0, 1), &plain), plain.to_string());
    }
}
