//! Small planar geometry helpers shared by every layer above.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A point in the scene's global frame, metres.
pub type Point = [f64; 2];

/// A planar pose: position and heading (rad, counter-clockwise from +x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub heading: f64,
}

impl Pose {
    /// A pose from its three values.
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Pose { x, y, heading }
    }

    /// `true` when all three values are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.heading.is_finite()
    }

    /// The point `forward` metres ahead of and `left` metres to the left of this pose.
    pub fn offset(&self, forward: f64, left: f64) -> Point {
        let (s, c) = self.heading.sin_cos();
        [
            self.x + c * forward - s * left,
            self.y + s * forward + c * left,
        ]
    }

    /// Expresses the global point `p` in this pose's frame (x forward, y left).
    pub fn to_local(&self, p: Point) -> Point {
        let (s, c) = self.heading.sin_cos();
        let dx = p[0] - self.x;
        let dy = p[1] - self.y;
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// Expresses the global pose `p` in this pose's frame: position by [`Pose::to_local`], heading
    /// relative and wrapped to (−π, π].
    pub fn to_local_pose(&self, p: &Pose) -> Pose {
        let q = self.to_local([p.x, p.y]);
        Pose::new(q[0], q[1], normalize_angle(p.heading - self.heading))
    }
}

/// `atan2(sin a, cos a)`: the angle wrapped to (−π, π].
pub fn normalize_angle(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

/// nuPlan's `principal_value`: ((a + π) mod 2π) − π with a floor modulo, range [−π, π).
pub fn principal_value(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// The four corners of a box with centre `(cx, cy)`, `heading`, `length` and `width`, in the order
/// front-left, rear-left, rear-right, front-right (a counter-clockwise ring).
pub fn box_corners(cx: f64, cy: f64, heading: f64, length: f64, width: f64) -> [Point; 4] {
    let centre = Pose::new(cx, cy, heading);
    let hl = length / 2.0;
    let hw = width / 2.0;
    [
        centre.offset(hl, hw),
        centre.offset(-hl, hw),
        centre.offset(-hl, -hw),
        centre.offset(hl, -hw),
    ]
}

/// The centre of a box of [`box_corners`] (the mean of its corners).
pub fn box_centre(corners: &[Point; 4]) -> Point {
    let c = corners;
    [
        (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
        (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
    ]
}

/// The heading of a box of [`box_corners`] (from its rear-left to its front-left corner).
pub fn box_heading(corners: &[Point; 4]) -> f64 {
    let [fl, rl, _, _] = corners;
    (fl[1] - rl[1]).atan2(fl[0] - rl[0])
}

/// The length of an open polyline.
pub fn polyline_length(points: &[Point]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}
