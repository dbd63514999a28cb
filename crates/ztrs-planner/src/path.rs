//! The paths PDM-Closed drives along: the route centre line, cleaned, resampled at 1 m and extended
//! straight, and its parallel offsets (NAVSIM's `PDMPath` and `parallel_discrete_path`).
//!
//! A [`Path`] is a polyline of poses with their cumulative arc length ("progress"). Positions are
//! interpolated linearly in progress; headings are interpolated on the unwrapped heading sequence and
//! wrapped to (−π, π]; progress outside [0, length] is clamped, as `PDMPath.interpolate` does. This module
//! does not look at agents or lights.

use crate::geometry::closest_on_segment;
use ztrs_scene::{Point, Pose, Scene, normalize_angle};

/// Resampling step of the route centre line, metres.
pub const RESAMPLE_STEP_M: f64 = 1.0;

/// A polyline of poses with cumulative arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    points: Vec<Point>,
    /// Unwrapped headings (consecutive differences within (−π, π]).
    headings: Vec<f64>,
    progress: Vec<f64>,
}

impl Path {
    /// A path through `poses` (at least 2, consecutive positions distinct). Headings are taken as given.
    pub(crate) fn from_poses(points: Vec<Point>, headings: Vec<f64>) -> Path {
        let mut progress = Vec::with_capacity(points.len());
        let mut s = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                let q = points[i - 1];
                s += (p[0] - q[0]).hypot(p[1] - q[1]);
            }
            progress.push(s);
        }
        let mut unwrapped = Vec::with_capacity(headings.len());
        for (i, &h) in headings.iter().enumerate() {
            if i == 0 {
                unwrapped.push(h);
            } else {
                let prev: f64 = unwrapped[i - 1];
                unwrapped.push(prev + normalize_angle(h - prev));
            }
        }
        Path {
            points,
            headings: unwrapped,
            progress,
        }
    }

    /// The route centre line of `scene`: `route.centerline` with repeated points removed, resampled every
    /// [`RESAMPLE_STEP_M`] (gaps between lanelets are bridged by the straight segment the resampling
    /// walks along), with headings from the resampled segments, and extended straight along its last
    /// heading until it is at least `min_ahead_m` longer than the ego's progress on it. `None` when the
    /// centre line has fewer than two distinct points.
    pub fn route_centerline(scene: &Scene, min_ahead_m: f64) -> Option<Path> {
        let mut raw: Vec<Point> = Vec::with_capacity(scene.route.centerline.len());
        for &p in &scene.route.centerline {
            if !(p[0].is_finite() && p[1].is_finite()) {
                continue;
            }
            if raw
                .last()
                .is_none_or(|q: &Point| (q[0] - p[0]).hypot(q[1] - p[1]) > 1e-6)
            {
                raw.push(p);
            }
        }
        if raw.len() < 2 {
            return None;
        }
        let mut points = resample(&raw, RESAMPLE_STEP_M);
        let ego = scene.ego.current.pose;
        let headings = segment_headings(&points);
        let path = Path::from_poses(points.clone(), headings);
        let ego_progress = path.project_heading_aware([ego.x, ego.y], ego.heading);
        let needed = ego_progress + min_ahead_m;
        if path.length() < needed {
            let n = points.len();
            let last = points[n - 1];
            let h = path.headings[n - 1];
            let extra = ((needed - path.length()) / RESAMPLE_STEP_M).ceil() as usize;
            for k in 1..=extra {
                let d = k as f64 * RESAMPLE_STEP_M;
                points.push([last[0] + d * h.cos(), last[1] + d * h.sin()]);
            }
            let headings = segment_headings(&points);
            return Some(Path::from_poses(points, headings));
        }
        Some(path)
    }

    /// The path shifted sideways by `offset` metres (positive to the left) pose by pose, keeping each
    /// pose's heading (NAVSIM's `parallel_discrete_path`); progress is measured anew along the shifted
    /// points. Consecutive shifted points that coincide (inside a tight curve) are dropped.
    pub fn offset(&self, offset: f64) -> Path {
        let mut points: Vec<Point> = Vec::with_capacity(self.points.len());
        let mut headings = Vec::with_capacity(self.points.len());
        for (p, &h) in self.points.iter().zip(&self.headings) {
            let q = [p[0] - offset * h.sin(), p[1] + offset * h.cos()];
            if points
                .last()
                .is_none_or(|r: &Point| (r[0] - q[0]).hypot(r[1] - q[1]) > 1e-9)
            {
                points.push(q);
                headings.push(h);
            }
        }
        Path::from_poses(points, headings)
    }

    /// Total arc length, metres.
    pub fn length(&self) -> f64 {
        self.progress.last().copied().unwrap_or(0.0)
    }

    /// The points.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The pose at `progress` (clamped to the path).
    pub fn interpolate(&self, progress: f64) -> Pose {
        let n = self.points.len();
        let s = progress.clamp(0.0, self.length());
        // First index i with progress[i] > s, so the segment is [i-1, i].
        let i = self.progress.partition_point(|&p| p <= s).clamp(1, n - 1);
        let (s0, s1) = (self.progress[i - 1], self.progress[i]);
        let f = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        let (a, b) = (self.points[i - 1], self.points[i]);
        let h = self.headings[i - 1] + f * (self.headings[i] - self.headings[i - 1]);
        Pose::new(
            a[0] + f * (b[0] - a[0]),
            a[1] + f * (b[1] - a[1]),
            normalize_angle(h),
        )
    }

    /// Progress of the point of the path nearest to `p` (the first such point on ties), as shapely's
    /// `project`.
    pub fn project(&self, p: Point) -> f64 {
        self.nearest(p, |_| true).unwrap_or(0.0)
    }

    /// Like [`Path::project`], but only over segments whose direction is within 90° of `heading`, when
    /// there is one within 10 m of `p` (so that an ego at the start of a U-turn is not projected onto the
    /// returning leg); otherwise plain [`Path::project`].
    pub fn project_heading_aware(&self, p: Point, heading: f64) -> f64 {
        let aligned = |i: usize| {
            let (a, b) = (self.points[i], self.points[i + 1]);
            let dir = (b[1] - a[1]).atan2(b[0] - a[0]);
            normalize_angle(dir - heading).abs() < std::f64::consts::FRAC_PI_2
        };
        match self.nearest_with_distance(p, aligned) {
            Some((s, d)) if d <= 10.0 => s,
            _ => self.project(p),
        }
    }

    /// The sub-polyline between two progress values (clamped), end points interpolated.
    pub fn substring(&self, from: f64, to: f64) -> Vec<Point> {
        let (from, to) = (from.clamp(0.0, self.length()), to.clamp(0.0, self.length()));
        let start = self.interpolate(from);
        let mut out = vec![[start.x, start.y]];
        for (p, &s) in self.points.iter().zip(&self.progress) {
            if s > from && s < to {
                out.push(*p);
            }
        }
        let end = self.interpolate(to);
        let end = [end.x, end.y];
        if out
            .last()
            .is_none_or(|q| (q[0] - end[0]).hypot(q[1] - end[1]) > 1e-9)
        {
            out.push(end);
        }
        out
    }

    fn nearest(&self, p: Point, keep: impl Fn(usize) -> bool) -> Option<f64> {
        self.nearest_with_distance(p, keep).map(|(s, _)| s)
    }

    fn nearest_with_distance(&self, p: Point, keep: impl Fn(usize) -> bool) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        for i in 0..self.points.len().saturating_sub(1) {
            if !keep(i) {
                continue;
            }
            let (f, d) = closest_on_segment(p, self.points[i], self.points[i + 1]);
            if best.is_none_or(|(_, bd)| d < bd) {
                let s = self.progress[i] + f * (self.progress[i + 1] - self.progress[i]);
                best = Some((s, d));
            }
        }
        best
    }
}

/// Points every `step` metres of arc length along `raw` (which has ≥ 2 distinct points), first and last
/// points included.
fn resample(raw: &[Point], step: f64) -> Vec<Point> {
    let mut out = vec![raw[0]];
    let mut carried = 0.0; // arc length walked since the last output point
    for w in raw.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let mut at = step - carried; // distance along this segment of the next output point
        while at <= len {
            let f = at / len;
            out.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
            at += step;
        }
        carried = len - (at - step);
    }
    let last = raw[raw.len() - 1];
    if let Some(q) = out.last() {
        let d = (q[0] - last[0]).hypot(q[1] - last[1]);
        if d > 1e-6 {
            out.push(last);
        }
    }
    out
}

/// Heading of each point: its outgoing segment (the last point takes the incoming one).
fn segment_headings(points: &[Point]) -> Vec<f64> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = if i + 1 < n {
                (points[i], points[i + 1])
            } else {
                (points[i - 1], points[i])
            };
            (b[1] - a[1]).atan2(b[0] - a[0])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(n: usize) -> Path {
        let points: Vec<Point> = (0..n).map(|i| [i as f64, 0.0]).collect();
        let headings = segment_headings(&points);
        Path::from_poses(points, headings)
    }

    #[test]
    fn resampling_keeps_the_ends_and_bridges_gaps() {
        // Two lanelets with a 2.5 m gap between them.
        let raw = vec![[0.0, 0.0], [3.5, 0.0], [6.0, 0.0], [10.0, 0.0]];
        let r = resample(&raw, 1.0);
        assert_eq!(r.len(), 11);
        for (i, p) in r.iter().enumerate() {
            assert!((p[0] - i as f64).abs() < 1e-12 && p[1] == 0.0, "{i}: {p:?}");
        }
        let r = resample(&[[0.0, 0.0], [2.5, 0.0]], 1.0);
        assert_eq!(r, vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.5, 0.0]]);
    }

    #[test]
    fn interpolate_project_and_substring() {
        let p = straight(11);
        assert_eq!(p.length(), 10.0);
        let q = p.interpolate(3.25);
        assert!((q.x - 3.25).abs() < 1e-12 && q.y == 0.0 && q.heading == 0.0);
        assert_eq!(p.interpolate(-5.0).x, 0.0);
        assert_eq!(p.interpolate(50.0).x, 10.0);
        assert!((p.project([4.4, 3.0]) - 4.4).abs() < 1e-12);
        assert_eq!(p.project([-3.0, 1.0]), 0.0);
        let sub = p.substring(2.5, 5.5);
        assert_eq!(
            sub,
            vec![[2.5, 0.0], [3.0, 0.0], [4.0, 0.0], [5.0, 0.0], [5.5, 0.0]]
        );
    }

    #[test]
    fn headings_interpolate_across_the_wrap() {
        let points = vec![[0.0, 0.0], [-1.0, 0.0], [-2.0, 0.0]];
        let headings = vec![3.1, -3.1, -3.1];
        let p = Path::from_poses(points, headings);
        let h = p.interpolate(0.5).heading;
        // Halfway between 3.1 and −3.1 the short way is π, not 0.
        assert!((h.abs() - std::f64::consts::PI).abs() < 1e-9, "{h}");
    }

    #[test]
    fn offsets_are_to_the_left_for_positive_values() {
        let p = straight(11).offset(1.0);
        assert!(p.points().iter().all(|q| (q[1] - 1.0).abs() < 1e-12));
        let p = straight(11).offset(-1.0);
        assert!(p.points().iter().all(|q| (q[1] + 1.0).abs() < 1e-12));
    }

    #[test]
    fn heading_aware_projection_picks_the_leg_the_ego_drives_on() {
        // A hairpin: out along y = 0 to x = 20, back along y = 3.
        let mut raw: Vec<Point> = (0..=20).map(|i| [i as f64, 0.0]).collect();
        raw.extend((0..=20).rev().map(|i| [i as f64, 3.0]));
        let headings = segment_headings(&raw);
        let p = Path::from_poses(raw, headings);
        // An ego at (5, 1.6) heading +x is nearer the returning leg (1.4 m) than the outgoing one (1.6 m).
        let plain = p.project([5.0, 1.6]);
        let aware = p.project_heading_aware([5.0, 1.6], 0.0);
        assert!(plain > 20.0, "{plain}");
        assert!((aware - 5.0).abs() < 1e-9, "{aware}");
    }
}
