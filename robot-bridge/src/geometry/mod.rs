//! The bridge's lowest layer, geometry: robot models read from URDF with each robot's
//! postures, forward kinematics, inverse kinematics and the writing plane. Pure functions of
//! their inputs; it imports nothing from the layers above (planning, I/O).

pub mod ik;
pub mod kinematics;
pub mod model;
pub mod plane;
