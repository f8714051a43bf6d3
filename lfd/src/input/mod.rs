//! Input: what learning reads, and what it makes of it before anything is fitted. Demonstrations
//! parsed from JSON or CSV and validated once (`demo`), rests cut from stroke ends (`rest`), the
//! working rate (`rate`) and the choice of which demonstrations to learn from (`selection`).

pub mod demo;
mod demo_csv;
pub mod rate;
pub mod rest;
pub mod selection;
