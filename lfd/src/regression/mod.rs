//! The regression stage (acag-spec §9): a stroke's mean trajectory with its variance from the
//! fitted mixtures (`gmr`), pinned onto the demonstrated ends (`end_pin`) and blended with the
//! demonstrations' aligned mean (`aligned_mean`) into the path its DMP follows.

pub mod aligned_mean;
pub mod end_pin;
pub mod gmr;
