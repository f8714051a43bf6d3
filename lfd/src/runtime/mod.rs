//! How the learn runs, apart from what it computes: its threads and where they run
//! (`schedule`, `placement`), and the vectorised and branch-free copies of its hottest loops
//! (`vectorised`, `fastmath`, `gather`). Private: nothing here changes a result.

pub(crate) mod fastmath;
pub(crate) mod gather;
pub(crate) mod placement;
pub(crate) mod schedule;
pub(crate) mod vectorised;
