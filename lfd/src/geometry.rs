//! Plane geometry that the quality scores and the end-to-end checks share: how far a point
//! lies from a segment or a polyline. Units are those of the points (m on the paper).

/// Distance from `point` to the segment from `a` to `b` (to `a` when the two coincide).
pub fn distance_to_segment(point: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length2 = dx * dx + dy * dy;
    let u = if length2 > 0.0 {
        (((point[0] - a[0]) * dx + (point[1] - a[1]) * dy) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (point[0] - a[0] - u * dx).hypot(point[1] - a[1] - u * dy)
}

/// Distance from `point` to the polyline through `path`; infinite when `path` has fewer
/// than two points.
pub fn distance_to_polyline(point: [f64; 2], path: &[[f64; 2]]) -> f64 {
    path.windows(2)
        .map(|pair| distance_to_segment(point, pair[0], pair[1]))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_reach_the_segment_inside_and_its_ends_outside() {
        let (a, b) = ([0.0, 0.0], [2.0, 0.0]);
        assert_eq!(distance_to_segment([1.0, 0.5], a, b), 0.5);
        assert_eq!(distance_to_segment([3.0, 0.0], a, b), 1.0);
        assert_eq!(distance_to_segment([-3.0, 4.0], a, b), 5.0);
        assert_eq!(distance_to_segment([3.0, 4.0], a, a), 5.0);
    }

    #[test]
    fn a_polyline_is_as_near_as_its_nearest_segment() {
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert_eq!(distance_to_polyline([1.5, 0.5], &path), 0.5);
        assert_eq!(distance_to_polyline([0.5, -0.25], &path), 0.25);
        assert_eq!(distance_to_polyline([0.0, 0.0], &path[..1]), f64::INFINITY);
    }
}
