//! The mixture stage (acag-spec §2–8): per output coordinate of an aligned stroke, a mixture of
//! conventional Gaussians and AcaGs over (t, x), fitted by EM. Its parts: the two component
//! kinds (`gaussian`, `acag` with its `parabola` axis), the mixture itself (`model`), the
//! preprocessing of (t, x) (`preprocess`), k-means++ seeding (`kmeans`), EM (`em`) with
//! over-relaxed steps (`overrelax`), the coreset of long inputs (`coreset`) and how many
//! components the data supports (`capacity`).

pub mod acag;
pub mod capacity;
pub mod coreset;
pub mod em;
pub mod gaussian;
pub mod kmeans;
pub mod model;
pub mod overrelax;
pub mod parabola;
pub mod preprocess;

pub use model::{Component, Mixture};
