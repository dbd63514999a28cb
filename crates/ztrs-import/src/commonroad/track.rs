//! One recorded obstacle as a track on the 10 Hz tick grid (a tick is 0.1 s): interpolation between
//! its samples (shortest arc for heading), speed, acceleration and yaw rate where the file lacks them.

use super::xml::RawObstacle;
use ztrs_scene::normalize_angle;

/// A track sample on the tick grid.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrackState {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) heading: f64,
    /// Signed longitudinal speed, m/s.
    pub(crate) speed: f64,
}

/// A track: the obstacle's samples at ticks `first + i * ticks_per_step`, possibly with gaps.
pub(crate) struct Track<'a> {
    pub(crate) obstacle: &'a RawObstacle,
    ticks: Vec<i64>,
    speeds: Vec<f64>,
    ticks_per_step: i64,
}

impl<'a> Track<'a> {
    pub(crate) fn new(obstacle: &'a RawObstacle, ticks_per_step: i64, dt: f64) -> Self {
        let s = &obstacle.states;
        let ticks: Vec<i64> = s.iter().map(|st| st.step * ticks_per_step).collect();
        let speeds = (0..s.len())
            .map(|i| {
                s[i].velocity.unwrap_or_else(|| {
                    // Displacement between neighbours, signed by the heading.
                    let (a, b) = (i.saturating_sub(1), (i + 1).min(s.len() - 1));
                    if a == b {
                        return 0.0;
                    }
                    let steps = (s[b].step - s[a].step) as f64;
                    let (dx, dy) = (s[b].x - s[a].x, s[b].y - s[a].y);
                    let along = dx * s[i].heading.cos() + dy * s[i].heading.sin();
                    along / (steps * dt)
                })
            })
            .collect();
        Track {
            obstacle,
            ticks,
            speeds,
            ticks_per_step,
        }
    }

    pub(crate) fn first_tick(&self) -> i64 {
        self.ticks[0]
    }

    pub(crate) fn last_tick(&self) -> i64 {
        self.ticks[self.ticks.len() - 1]
    }

    /// `true` when the samples cover `[from, to]` without a missing step.
    pub(crate) fn covers_without_gap(&self, from: i64, to: i64) -> bool {
        if from < self.first_tick() || to > self.last_tick() {
            return false;
        }
        self.ticks
            .windows(2)
            .all(|w| w[1] <= from || w[0] >= to || w[1] - w[0] <= self.ticks_per_step)
    }

    /// The segment `(i, i + 1, t)` that brackets `tick`, or `None` outside the track.
    fn bracket(&self, tick: i64) -> Option<(usize, usize, f64)> {
        if tick < self.first_tick() || tick > self.last_tick() {
            return None;
        }
        let i = self.ticks.partition_point(|&t| t <= tick).saturating_sub(1);
        if i + 1 >= self.ticks.len() {
            return Some((i, i, 0.0));
        }
        let span = (self.ticks[i + 1] - self.ticks[i]) as f64;
        Some((i, i + 1, (tick - self.ticks[i]) as f64 / span))
    }

    /// The interpolated state at `tick`, or `None` outside the track.
    pub(crate) fn at(&self, tick: i64) -> Option<TrackState> {
        let (i, j, t) = self.bracket(tick)?;
        let (a, b) = (&self.obstacle.states[i], &self.obstacle.states[j]);
        let dh = normalize_angle(b.heading - a.heading);
        Some(TrackState {
            x: a.x + (b.x - a.x) * t,
            y: a.y + (b.y - a.y) * t,
            heading: normalize_angle(a.heading + dh * t),
            speed: self.speeds[i] + (self.speeds[j] - self.speeds[i]) * t,
        })
    }

    /// Longitudinal acceleration at `tick`: the file's values where both neighbours have one, else the
    /// central difference of the speed over one source step.
    pub(crate) fn acceleration(&self, tick: i64, dt_tick: f64) -> f64 {
        if let Some((i, j, t)) = self.bracket(tick) {
            let (a, b) = (&self.obstacle.states[i], &self.obstacle.states[j]);
            // The 0.0 of an initial state without recorded acceleration (SinD) is not a measurement.
            if let (Some(aa), Some(ab)) = (a.acceleration, b.acceleration)
                && i != j
                && !(aa == 0.0 && i == 0)
            {
                return aa + (ab - aa) * t;
            }
        }
        let h = self.ticks_per_step;
        let lo = (tick - h).max(self.first_tick());
        let hi = (tick + h).min(self.last_tick());
        if hi <= lo {
            return 0.0;
        }
        match (self.at(lo), self.at(hi)) {
            (Some(a), Some(b)) => (b.speed - a.speed) / ((hi - lo) as f64 * dt_tick),
            _ => 0.0,
        }
    }

    /// Yaw rate at `tick` by the central difference of the heading over one source step.
    pub(crate) fn yaw_rate(&self, tick: i64, dt_tick: f64) -> f64 {
        let h = self.ticks_per_step;
        let lo = (tick - h).max(self.first_tick());
        let hi = (tick + h).min(self.last_tick());
        if hi <= lo {
            return 0.0;
        }
        match (self.at(lo), self.at(hi)) {
            (Some(a), Some(b)) => {
                normalize_angle(b.heading - a.heading) / ((hi - lo) as f64 * dt_tick)
            }
            _ => 0.0,
        }
    }

    /// The tick spans between two samples farther apart than one source step.
    pub(crate) fn gaps(&self) -> Vec<(i64, i64)> {
        self.ticks
            .windows(2)
            .filter(|w| w[1] - w[0] > self.ticks_per_step)
            .map(|w| (w[0], w[1]))
            .collect()
    }

    /// Largest distance of any sample from the first one.
    pub(crate) fn max_displacement(&self) -> f64 {
        let s = &self.obstacle.states;
        s.iter()
            .map(|p| (p.x - s[0].x).hypot(p.y - s[0].y))
            .fold(0.0, f64::max)
    }
}
