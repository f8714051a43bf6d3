//! Quill's viewer: rerun recordings of demonstrations, mixtures (Gaussian ellipses and AcaG
//! bent axes), GMR, DMP rollouts and robot motion, for offline review; PNG figures of the
//! same for papers and reports; and a live recorder of the Zenoh key space.

pub mod error;
pub mod figures;
pub mod live;
pub mod record;
pub mod shapes;
pub mod writing;

pub use error::ViewerError;
pub use record::{Summary, log_all, render_bytes};
