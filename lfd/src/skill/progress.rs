//! How long learning reports its progress and hears a request to stop, without knowing who
//! listens (a progress bar, a job runner, a Zenoh publisher).

/// A stage of learning one stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Time alignment of the demonstrations.
    Align,
    /// Mixture fitting by EM.
    Mixture,
    /// Gaussian mixture regression.
    Regression,
    /// DMP fitting and reproduction.
    Dmp,
}

impl Stage {
    /// Lower-case name, as reported to users.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Align => "align",
            Stage::Mixture => "mixture",
            Stage::Regression => "gmr",
            Stage::Dmp => "dmp",
        }
    }
}

/// Progress events of one learning run.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A stage of a stroke started.
    Stage {
        /// Stroke index.
        stroke: usize,
        /// The stage.
        stage: Stage,
    },
    /// One EM iteration finished.
    EmIteration {
        /// Stroke index.
        stroke: usize,
        /// Output coordinate.
        dim: usize,
        /// Number of components being fitted.
        components: usize,
        /// Restart index (0-based).
        restart: usize,
        /// Iteration (1-based).
        iteration: usize,
        /// Log-likelihood of the parameters before this iteration's M-step (z-space).
        log_likelihood: f64,
    },
    /// A mixture fit finished.
    MixtureDone {
        /// Stroke index.
        stroke: usize,
        /// Output coordinate.
        dim: usize,
    },
}

/// Receives progress and may ask learning to stop. Called from several threads.
pub trait Observer: Sync {
    /// Called for every event; the default ignores it.
    fn event(&self, _event: &Event) {}

    /// Polled between EM iterations and stages; `true` stops learning with
    /// [`crate::LearnError::Cancelled`].
    fn cancelled(&self) -> bool {
        false
    }

    /// Called with each stroke once it is learned (`stroke` is its index), on the thread that
    /// learned it, while the other strokes may still be learning: the place for per-stroke
    /// work that need not wait for the whole skill, such as its JSON (see
    /// [`crate::Skill::to_json_with_strokes`]). The default ignores it.
    fn stroke_learned(&self, _stroke: usize, _learned: &crate::skill::model::SkillStroke) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}
