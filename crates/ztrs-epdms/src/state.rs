//! The simulated ego state (11 values at the rear axle, as NAVSIM stores them) and the time base.

use ztrs_scene::{EgoState, Pose};

/// States per simulated trajectory: t = 0, 0.1, …, 4.0 s.
pub const NUM_STATES: usize = 41;
/// Simulation step, seconds.
pub const DT: f64 = 0.1;

/// One ego state at the rear axle: pose, body-frame velocity and acceleration, steering, yaw rate and
/// yaw acceleration. The array order of [`State::to_array`] is NAVSIM's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Forward acceleration, m/s².
    pub ax: f64,
    /// Leftward acceleration, m/s².
    pub ay: f64,
    /// Steering angle, rad.
    pub steering_angle: f64,
    /// Steering rate, rad/s.
    pub steering_rate: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Yaw acceleration, rad/s².
    pub yaw_accel: f64,
}

/// The 41 simulated states of one trajectory.
pub type SimulatedStates = [State; NUM_STATES];

impl State {
    /// The ego status as NAVSIM turns it into state 0: steering, yaw rate and yaw acceleration are 0.
    pub fn from_ego(ego: &EgoState) -> Self {
        State {
            x: ego.pose.x,
            y: ego.pose.y,
            heading: ego.pose.heading,
            vx: ego.vx,
            vy: ego.vy,
            ax: ego.ax,
            ay: ego.ay,
            ..State::default()
        }
    }

    /// `[x, y, heading, vx, vy, ax, ay, steering_angle, steering_rate, yaw_rate, yaw_accel]`.
    pub fn to_array(&self) -> [f64; 11] {
        [
            self.x,
            self.y,
            self.heading,
            self.vx,
            self.vy,
            self.ax,
            self.ay,
            self.steering_angle,
            self.steering_rate,
            self.yaw_rate,
            self.yaw_accel,
        ]
    }

    /// The inverse of [`State::to_array`].
    pub fn from_array(a: [f64; 11]) -> Self {
        State {
            x: a[0],
            y: a[1],
            heading: a[2],
            vx: a[3],
            vy: a[4],
            ax: a[5],
            ay: a[6],
            steering_angle: a[7],
            steering_rate: a[8],
            yaw_rate: a[9],
            yaw_accel: a[10],
        }
    }

    /// The rear-axle pose.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.heading)
    }

    /// hypot(vx, vy), the speed NC and TTC use.
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }
}
