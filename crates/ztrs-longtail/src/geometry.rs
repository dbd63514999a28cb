//! The geometry the generator needs beyond `ztrs_scene`'s spatial queries (the Frenet frame along the
//! route, box overlap, the drivable area, re-exported here): the lane beside the route at a lateral
//! offset. A placement check, not a score.

use ztrs_scene::Map;
use ztrs_scene::PolylineFrame;

/// A lane beside the route: its centre line's signed left offset from the route at the query point and
/// whether it runs the same way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SideLane {
    /// Left offset of the lane's centre line, m (negative: to the right).
    pub offset: f64,
    /// `true` when the lane runs in the route's direction.
    pub same_direction: bool,
}

/// The lane whose centre line passes closest to the route point at `s`, on the side `left` (or right),
/// between `min_m` and `max_m` away, running the same way (`same = true`) or against it, and roughly
/// parallel there (heading within 20° of the route's, or of its reverse). Checked at `s` and at
/// `s + along_m`; the offsets must agree within 0.6 m (the lane stays beside the route).
pub fn side_lane(
    map: &Map,
    frame: &PolylineFrame,
    s: f64,
    along_m: f64,
    left: bool,
    same: bool,
    (min_m, max_m): (f64, f64),
) -> Option<SideLane> {
    let at = |s: f64| -> Option<f64> {
        let heading = frame.heading(s);
        let base = frame.to_global(s, 0.0);
        let mut best: Option<f64> = None;
        for lane in &map.lanes {
            for w in lane.centerline.windows(2) {
                let (a, b) = (w[0], w[1]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len2 = dx * dx + dy * dy;
                if len2 < 1e-9 {
                    continue;
                }
                let lane_heading = dy.atan2(dx);
                let diff = ztrs_scene::normalize_angle(lane_heading - heading);
                let parallel = if same {
                    diff.abs() < 20f64.to_radians()
                } else {
                    diff.abs() > 160f64.to_radians()
                };
                if !parallel {
                    continue;
                }
                // Where the route's normal through `base` crosses this segment.
                let (nx, ny) = (-heading.sin(), heading.cos());
                let denom = dx * ny - dy * nx;
                if denom.abs() < 1e-9 {
                    continue;
                }
                let t = ((base[0] - a[0]) * ny - (base[1] - a[1]) * nx) / denom;
                if !(0.0..=1.0).contains(&t) {
                    continue;
                }
                let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
                let offset = (qx - base[0]) * nx + (qy - base[1]) * ny;
                let side_ok = if left { offset > 0.0 } else { offset < 0.0 };
                if side_ok
                    && (min_m..=max_m).contains(&offset.abs())
                    && best.is_none_or(|b: f64| offset.abs() < b.abs())
                {
                    best = Some(offset);
                }
            }
        }
        best
    };
    let first = at(s)?;
    let second = at(s + along_m)?;
    ((first - second).abs() <= 0.6).then_some(SideLane {
        offset: 0.5 * (first + second),
        same_direction: same,
    })
}
