//! The shape of a demonstration upload (architecture.md §1), for the OpenAPI document only:
//! parsing and validation live in `lfd::demo`. JSON Schema can say the shape and the sizes;
//! the rest of a demonstration's rules (time strictly increasing, one dimension throughout)
//! it cannot, and the server answers 422 for those.

// These types exist to generate the schema; nothing constructs them.
#![allow(dead_code)]

use serde::Serialize;
use utoipa::ToSchema;

/// One stroke: at least 8 samples. Other fields are ignored.
#[derive(Serialize, ToSchema)]
pub struct StrokeUpload {
    /// Sample times, s, strictly increasing.
    #[schema(min_items = 8)]
    t: Vec<f64>,
    /// Positions, m, one array per sample, all of one dimension (`xy` is accepted as an
    /// alias).
    #[schema(min_items = 8)]
    p: Vec<Vec<f64>>,
}

/// One demonstration: its strokes in writing order. Other fields are ignored.
#[derive(Serialize, ToSchema)]
pub struct DemoUpload {
    /// At least one stroke.
    #[schema(min_items = 1)]
    strokes: Vec<StrokeUpload>,
}

/// A demonstration set. Other fields are ignored.
#[derive(Serialize, ToSchema)]
pub struct DemoSetUpload {
    /// At least one demonstration.
    #[schema(min_items = 1)]
    demos: Vec<DemoUpload>,
}

/// What `POST /v1/skills/{id}/demos` takes as JSON: a set or one demonstration.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum Upload {
    /// `{"demos": [...]}`.
    Set(DemoSetUpload),
    /// `{"strokes": [...]}`.
    One(DemoUpload),
}
