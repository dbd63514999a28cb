//! The two comfort metrics of EPDMS: HC (history comfort, spec 4.8) and EC (two-frame extended comfort,
//! spec 4.9), with the Savitzky–Golay helpers they are built on (spec 4.10).
//!
//! - [`history_states`] interpolates the logged past (2 Hz) into the 10 Hz states HC puts in front of
//!   every simulated trajectory (14 at −1.5 … −0.2 s for the standard history).
//! - [`history_comfort`] evaluates the six HC checks on history + 41 simulated states and reports each
//!   check's margin.
//! - [`extended_comfort`] is EC as NAVSIM's scene aggregator computes it (the official EPDMS EC):
//!   previous frame's states 5 … 40 against the current frame's states 0 … 35, features on the sliced
//!   arrays. [`extended_comfort_ztrs`] is the ZTRS training variant (features on the full 41 states,
//!   sliced afterwards). [`comfort_series`] + [`extended_comfort_from_series`] split the ZTRS variant so
//!   that the per-trajectory features can be stored (reward table) and EC between any two trajectories
//!   evaluated later without re-simulating.
//! - [`SavgolFilter`], [`savgol_filter`], [`round8`], [`unwrap_headings`]: the building blocks, with
//!   scipy's and numpy's semantics.
//!
//! Every step follows the reference's floating-point order where it is known (interpolation, unwrap,
//! centre shift, the filters' interior sums, numpy's pairwise `mean`); see [`SavgolFilter`] for the one
//! place (the filters' edge fits) where results can differ from scipy at rounding level.
//!
//! What this module does not do: simulate (the states come from [`crate::simulation`]), decide whether a
//! scene has a past trajectory or a previous frame (the caller does), or compute the frame overlap from
//! timestamps (EC assumes NAVSIM's 0.5 s between frames, i.e. an overlap of [`EC_OVERLAP`] steps).
//! [`history_comfort`], [`extended_comfort`], [`extended_comfort_ztrs`], [`comfort_series`] and
//! [`extended_comfort_from_series`] allocate nothing for histories of up to 87 states.

mod savgol;
#[cfg(test)]
mod tests;

pub use savgol::{SavgolFilter, round8, savgol_filter, unwrap_headings};

use crate::{DT, NUM_STATES, SimulatedStates, State};
use std::sync::LazyLock;
use ztrs_scene::{TimedEgoState, principal_value};

/// Bounds of the HC longitudinal acceleration (centre of the box), m/s², strict: `lo < a < hi`.
pub const HC_LON_ACCEL_BOUNDS: (f64, f64) = (-4.05, 2.40);
/// HC bound on |lateral acceleration|, m/s² (strict).
pub const HC_MAX_ABS_LAT_ACCEL: f64 = 4.89;
/// HC bound on |jerk| (magnitude of the rear-axle acceleration, differentiated), m/s³ (strict).
pub const HC_MAX_ABS_JERK: f64 = 8.37;
/// HC bound on |longitudinal jerk|, m/s³ (strict).
pub const HC_MAX_ABS_LON_JERK: f64 = 4.13;
/// HC bound on |yaw acceleration|, rad/s² (strict).
pub const HC_MAX_ABS_YAW_ACCEL: f64 = 1.93;
/// HC bound on |yaw rate|, rad/s (strict).
pub const HC_MAX_ABS_YAW_RATE: f64 = 0.95;
/// Names of the six HC checks in the order of [`HistoryComfort::checks`] (`hc_checks` of the
/// conformance suite).
pub const HC_CHECK_NAMES: [&str; 6] = [
    "lon_accel",
    "lat_accel",
    "jerk",
    "lon_jerk",
    "yaw_accel",
    "yaw_rate",
];

/// EC bound on the RMS acceleration difference, m/s² (inclusive).
pub const EC_MAX_RMS_ACCELERATION: f64 = 0.7;
/// EC bound on the RMS jerk difference, m/s³ (inclusive).
pub const EC_MAX_RMS_JERK: f64 = 0.5;
/// EC bound on the RMS yaw-rate difference, rad/s (inclusive).
pub const EC_MAX_RMS_YAW_RATE: f64 = 0.1;
/// EC bound on the RMS yaw-acceleration difference, rad/s² (inclusive).
pub const EC_MAX_RMS_YAW_ACCEL: f64 = 0.1;
/// Steps between the previous and the current frame (0.5 s at [`DT`]).
pub const EC_OVERLAP: usize = 5;
/// Samples EC compares: `NUM_STATES − EC_OVERLAP`.
pub const EC_SAMPLES: usize = NUM_STATES - EC_OVERLAP;

/// Rear axle → box centre of the Pacifica, m (nuPlan's centre shift of the acceleration).
const REAR_AXLE_TO_CENTER: f64 = 1.461;
/// The reference's t0 in µs; history times are converted to integer µs around it.
const T0_US: i64 = 1_000_000_000;
/// History sampling step, µs.
const HISTORY_STEP_US: i64 = 100_000;
/// Samples HC and EC handle on the stack (history + 41); longer inputs fall back to the heap.
const STACK_SAMPLES: usize = 128;

/// Acceleration smoothing: window 8, order 2 (nuPlan `_extract_ego_acceleration`).
static SMOOTH8: LazyLock<SavgolFilter> =
    LazyLock::new(|| SavgolFilter::build_checked(8, 2, 0, 1.0));
/// Jerk: window 15, order 2, first derivative, Δ = 0.1 s.
static DERIV15: LazyLock<SavgolFilter> =
    LazyLock::new(|| SavgolFilter::build_checked(15, 2, 1, DT));
/// Yaw rate: window 5 (the default; the declared 15 is never passed), order 2, first derivative.
static YAW_RATE5: LazyLock<SavgolFilter> =
    LazyLock::new(|| SavgolFilter::build_checked(5, 2, 1, DT));
/// HC yaw acceleration: window 5, order 3, second derivative.
static YAW_ACCEL5_P3: LazyLock<SavgolFilter> =
    LazyLock::new(|| SavgolFilter::build_checked(5, 3, 2, DT));
/// EC yaw acceleration: window 5, order 2, second derivative.
static YAW_ACCEL5_P2: LazyLock<SavgolFilter> =
    LazyLock::new(|| SavgolFilter::build_checked(5, 2, 2, DT));

impl SavgolFilter {
    /// The constructor for the module's constant, valid parameters.
    fn build_checked(window: usize, polyorder: usize, deriv: usize, delta: f64) -> Self {
        match SavgolFilter::new(window, polyorder, deriv, delta) {
            Some(filter) => filter,
            None => unreachable!("constant filter parameters are valid"),
        }
    }
}

/// The history states HC prepends to each simulated trajectory (spec 4.8, conformance README 2.2).
///
/// `history` are the logged past ego states (times in seconds relative to t0, ascending, distinct; the
/// last one is normally the current state at t = 0). As NAVSIM does, the times are taken in integer µs,
/// sampled with `arange(start, end, 0.1 s)` and the last sample is dropped: for the standard history
/// (−1.5, −1.0, −0.5, 0 s) that gives 14 states at −1.5 … −0.2 s. Each is scipy's `interp1d` (linear) of
/// x, y, vx, vy, ax, ay and of the `np.unwrap`ped heading, mapped back with `principal_value`; steering
/// angle and rate, yaw rate and yaw acceleration are 0. Positions go through nuPlan's rear axle → box
/// centre → rear axle round trip (`EgoState`'s `CarFootprint`) before and after the interpolation, as
/// in the reference; that changes them only in the last bits.
///
/// Fewer than two history states give an empty result (NAVSIM cannot build its interpolated trajectory
/// from them); [`history_comfort`] treats an empty history as "no past trajectory".
pub fn history_states(history: &[TimedEgoState]) -> Vec<State> {
    if history.len() < 2 {
        return Vec::new();
    }
    let times_us: Vec<i64> = history
        .iter()
        .map(|h| T0_US + (h.t * 1e6).round() as i64)
        .collect();
    let nodes: Vec<f64> = times_us.iter().map(|&t| t as f64).collect();
    let headings = np_unwrap(history.iter().map(|h| h.state.pose.heading));
    let node_positions: Vec<(f64, f64)> = history
        .iter()
        .map(|h| footprint_round_trip(h.state.pose.x, h.state.pose.y, h.state.pose.heading))
        .collect();
    let start = times_us[0];
    let end = times_us[times_us.len() - 1];
    let mut samples: Vec<i64> = (0..)
        .map(|k| start + k * HISTORY_STEP_US)
        .take_while(|&t| t < end)
        .collect();
    let _ = samples.pop();
    samples
        .into_iter()
        .map(|t_us| {
            let t = t_us as f64;
            // scipy's `_call_linear`: searchsorted (left), clipped to [1, n − 1].
            let hi = nodes.partition_point(|&x| x < t).clamp(1, nodes.len() - 1);
            let lo = hi - 1;
            let dx = nodes[hi] - nodes[lo];
            let offset = t - nodes[lo];
            let interp = |y_lo: f64, y_hi: f64| (y_hi - y_lo) / dx * offset + y_lo;
            let (a, b) = (&history[lo].state, &history[hi].state);
            let heading = principal_value(interp(headings[lo], headings[hi]));
            let (x, y) = footprint_round_trip(
                interp(node_positions[lo].0, node_positions[hi].0),
                interp(node_positions[lo].1, node_positions[hi].1),
                heading,
            );
            State {
                x,
                y,
                heading,
                vx: interp(a.vx, b.vx),
                vy: interp(a.vy, b.vy),
                ax: interp(a.ax, b.ax),
                ay: interp(a.ay, b.ay),
                ..State::default()
            }
        })
        .collect()
}

/// The rear-axle position as a nuPlan `EgoState` returns it: `CarFootprint` stores the box centre
/// (rear axle + d·(cos h, sin h)) and gives the rear axle back as centre − d·(cos h, sin h), which
/// is not always the input to the last bit (near the origin it often is not).
fn footprint_round_trip(x: f64, y: f64, heading: f64) -> (f64, f64) {
    let (sin, cos) = (heading.sin(), heading.cos());
    let (cx, cy) = (x + REAR_AXLE_TO_CENTER * cos, y + REAR_AXLE_TO_CENTER * sin);
    (
        cx + -REAR_AXLE_TO_CENTER * cos,
        cy + -REAR_AXLE_TO_CENTER * sin,
    )
}

/// numpy's `np.unwrap` (period 2π, discont π) of a sequence of angles.
fn np_unwrap(angles: impl Iterator<Item = f64>) -> Vec<f64> {
    let period = 2.0 * std::f64::consts::PI;
    let high = period / 2.0;
    let low = -high;
    let mut out = Vec::new();
    let mut previous: Option<f64> = None;
    let mut correction = 0.0;
    for a in angles {
        if let Some(p) = previous {
            let dd = a - p;
            let mut ddmod = (dd - low).rem_euclid(period) + low;
            if ddmod == low && dd > 0.0 {
                ddmod = high;
            }
            let ph_correct = if dd.abs() < high { 0.0 } else { ddmod - dd };
            correction += ph_correct;
            out.push(a + correction);
        } else {
            out.push(a);
        }
        previous = Some(a);
    }
    out
}

/// HC of one simulated trajectory: the six checks, their margins and the verdict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryComfort {
    /// HC = 1: every check passes (or there is no history).
    pub comfortable: bool,
    /// The checks in the order of [`HC_CHECK_NAMES`]: lon accel, lat accel, jerk magnitude, lon jerk,
    /// yaw accel, yaw rate. A check passes when every sample lies strictly inside its bounds.
    pub checks: [bool; 6],
    /// Per check, the worst sample's distance to its bound, `min_i min(hi − x_i, x_i − lo)`: positive
    /// inside, zero or negative when violated (NaN when a sample is NaN). `+∞` without history.
    pub margins: [f64; 6],
}

impl HistoryComfort {
    /// The value for "no past trajectory": HC = 1, nothing tested.
    fn without_history() -> Self {
        HistoryComfort {
            comfortable: true,
            checks: [true; 6],
            margins: [f64::INFINITY; 6],
        }
    }
}

/// HC (spec 4.8): the comfort checks on `history` (from [`history_states`]) followed by the 41 simulated
/// states, all treated as equally spaced at 0.1 s (as NAVSIM does, although there is a 0.2 s gap
/// between the last history sample and t = 0).
///
/// | check | signal (rounded to 8 decimals after every filter) | bound (strict) |
/// |---|---|---|
/// | lon accel | SG8(ax + d·ω² + d·α), the box-centre acceleration, d = 1.461 m | (−4.05, 2.40) |
/// | lat accel | SG8(ay) | ±4.89 |
/// | jerk | SG15′(SG8(hypot(ax, ay))) | ±8.37 |
/// | lon jerk | SG15′(lon accel) | ±4.13 |
/// | yaw accel | SG5″ (order 3) of the unwrapped heading | ±1.93 |
/// | yaw rate | SG5′ (order 2) of the unwrapped heading | ±0.95 |
///
/// An empty `history` means "no past trajectory": HC = 1 with every margin `+∞` (NAVSIM skips the
/// metric then; the human-filter run is always in this case).
pub fn history_comfort(history: &[State], simulated: &SimulatedStates) -> HistoryComfort {
    if history.is_empty() {
        return HistoryComfort::without_history();
    }
    let n = history.len() + NUM_STATES;
    let state = |i: usize| {
        if i < history.len() {
            &history[i]
        } else {
            &simulated[i - history.len()]
        }
    };
    with_scratch::<4, _>(n, |[raw, a, b, heading]| {
        let mut checks = [false; 6];
        let mut margins = [0.0; 6];
        let mut record = |index: usize, values: &[f64], lo: f64, hi: f64| {
            (checks[index], margins[index]) = bound_margin(values, lo, hi);
        };
        // Longitudinal acceleration at the box centre, and its jerk.
        for (i, r) in raw.iter_mut().enumerate() {
            let s = state(i);
            *r = (s.ax + REAR_AXLE_TO_CENTER * (s.yaw_rate * s.yaw_rate))
                + REAR_AXLE_TO_CENTER * s.yaw_accel;
        }
        SMOOTH8.apply_round8(raw, a);
        record(0, a, HC_LON_ACCEL_BOUNDS.0, HC_LON_ACCEL_BOUNDS.1);
        DERIV15.apply_round8(a, b);
        record(3, b, -HC_MAX_ABS_LON_JERK, HC_MAX_ABS_LON_JERK);
        // Lateral acceleration (the centre shift adds 0 to y).
        for (i, r) in raw.iter_mut().enumerate() {
            *r = state(i).ay;
        }
        SMOOTH8.apply_round8(raw, a);
        record(1, a, -HC_MAX_ABS_LAT_ACCEL, HC_MAX_ABS_LAT_ACCEL);
        // Jerk of the rear-axle acceleration magnitude.
        for (i, r) in raw.iter_mut().enumerate() {
            *r = acceleration_magnitude(state(i));
        }
        SMOOTH8.apply_round8(raw, a);
        DERIV15.apply_round8(a, b);
        record(2, b, -HC_MAX_ABS_JERK, HC_MAX_ABS_JERK);
        // Yaw acceleration and yaw rate of the unwrapped heading.
        for (i, r) in raw.iter_mut().enumerate() {
            *r = state(i).heading;
        }
        unwrap_headings(raw, heading);
        YAW_ACCEL5_P3.apply_round8(heading, b);
        record(4, b, -HC_MAX_ABS_YAW_ACCEL, HC_MAX_ABS_YAW_ACCEL);
        YAW_RATE5.apply_round8(heading, b);
        record(5, b, -HC_MAX_ABS_YAW_RATE, HC_MAX_ABS_YAW_RATE);
        HistoryComfort {
            comfortable: checks.iter().all(|&c| c),
            checks,
            margins,
        }
    })
}

/// `np.hypot(ax, ay)`. `hypot(x, ±0) = |x|` exactly, and every simulated state after t = 0 has
/// `ay = 0`, so the (slow) `hypot` call is skipped then.
fn acceleration_magnitude(s: &State) -> f64 {
    if s.ay == 0.0 {
        s.ax.abs()
    } else {
        s.ax.hypot(s.ay)
    }
}

/// `(every lo < x < hi, min over x of min(hi − x, x − lo))`; a NaN sample gives `(false, NaN)`.
fn bound_margin(values: &[f64], lo: f64, hi: f64) -> (bool, f64) {
    let mut inside = true;
    let mut worst = f64::INFINITY;
    for &x in values {
        if x.is_nan() {
            return (false, f64::NAN);
        }
        inside &= x > lo && x < hi;
        worst = worst.min((hi - x).min(x - lo));
    }
    (inside, worst)
}

/// Runs `f` with `K` zeroed scratch buffers of `n` samples each, on the stack when they fit.
fn with_scratch<const K: usize, R>(n: usize, f: impl FnOnce([&mut [f64]; K]) -> R) -> R {
    let mut stack = [0.0; STACK_SAMPLES * 4];
    let mut heap = Vec::new();
    let storage: &mut [f64] = if n * K <= stack.len() {
        &mut stack[..n * K]
    } else {
        heap.resize(n * K, 0.0);
        &mut heap
    };
    let mut chunks = storage.chunks_exact_mut(n);
    f(std::array::from_fn(|_| chunks.next().unwrap_or_default()))
}

/// EC of one pair of frames: the four RMS differences and the verdict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtendedComfort {
    /// EC = 1: every RMS difference is within its bound (inclusive).
    pub comfortable: bool,
    /// RMS of the smoothed acceleration-magnitude difference, m/s² (≤ 0.7).
    pub rms_acceleration: f64,
    /// RMS of the jerk difference, m/s³ (≤ 0.5).
    pub rms_jerk: f64,
    /// RMS of the yaw-rate difference, rad/s (≤ 0.1).
    pub rms_yaw_rate: f64,
    /// RMS of the yaw-acceleration difference, rad/s² (≤ 0.1).
    pub rms_yaw_accel: f64,
}

impl ExtendedComfort {
    /// The verdict from the four RMS values.
    fn from_rms(
        rms_acceleration: f64,
        rms_jerk: f64,
        rms_yaw_rate: f64,
        rms_yaw_accel: f64,
    ) -> Self {
        ExtendedComfort {
            comfortable: rms_acceleration <= EC_MAX_RMS_ACCELERATION
                && rms_jerk <= EC_MAX_RMS_JERK
                && rms_yaw_rate <= EC_MAX_RMS_YAW_RATE
                && rms_yaw_accel <= EC_MAX_RMS_YAW_ACCEL,
            rms_acceleration,
            rms_jerk,
            rms_yaw_rate,
            rms_yaw_accel,
        }
    }
}

/// The four EC features of one trajectory (nuPlan's `extract_features`), each rounded to 8 decimals:
/// acceleration = SG8(hypot(ax, ay)), jerk = SG15′(acceleration), yaw rate = SG5′ (order 2) and yaw
/// acceleration = SG5″ (order 2) of the unwrapped heading. `scratch` must be as long as `states`.
fn ec_features(
    states: &[State],
    [acc, jerk, yaw_rate, yaw_accel]: [&mut [f64]; 4],
    scratch: &mut [f64],
) {
    for (r, s) in scratch.iter_mut().zip(states) {
        *r = acceleration_magnitude(s);
    }
    SMOOTH8.apply_round8(scratch, acc);
    DERIV15.apply_round8(acc, jerk);
    // The raw headings go through `yaw_rate`, the unwrapped ones through `scratch`.
    for (r, s) in yaw_rate.iter_mut().zip(states) {
        *r = s.heading;
    }
    unwrap_headings(yaw_rate, scratch);
    YAW_RATE5.apply_round8(scratch, yaw_rate);
    YAW_ACCEL5_P2.apply_round8(scratch, yaw_accel);
}

/// numpy's sum of a contiguous f64 array (`np.add.reduce`, pairwise summation with 8 accumulators).
fn numpy_sum(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        x.iter().fold(0.0, |acc, v| acc + v)
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&x[..8]);
        let full = n - n % 8;
        for block in x[8..full].chunks_exact(8) {
            for (acc, v) in r.iter_mut().zip(block) {
                *acc += v;
            }
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &x[full..] {
            res += v;
        }
        res
    } else {
        let mut half = n / 2;
        half -= half % 8;
        numpy_sum(&x[..half]) + numpy_sum(&x[half..])
    }
}

/// `sqrt(mean((a − b)²))` with numpy's summation order. `a` and `b` have `EC_SAMPLES` elements.
pub fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    let mut squares = [0.0; EC_SAMPLES];
    for ((s, x), y) in squares.iter_mut().zip(a).zip(b) {
        let d = x - y;
        *s = d * d;
    }
    (numpy_sum(&squares) / EC_SAMPLES as f64).sqrt()
}

/// EC as NAVSIM's scene aggregator computes it (`SceneAggregator._compute_two_frame_comfort`, the
/// official EPDMS EC): the current frame's states 0 … 35 against the previous frame's states 5 … 40
/// (the previous frame started 0.5 s earlier), with the features computed on these 36-sample arrays.
pub fn extended_comfort(previous: &SimulatedStates, current: &SimulatedStates) -> ExtendedComfort {
    let mut prev = [[0.0; EC_SAMPLES]; 4];
    let mut cur = [[0.0; EC_SAMPLES]; 4];
    let mut scratch = [0.0; EC_SAMPLES];
    ec_features(
        &previous[EC_OVERLAP..],
        prev.each_mut().map(|a| &mut a[..]),
        &mut scratch,
    );
    ec_features(
        &current[..EC_SAMPLES],
        cur.each_mut().map(|a| &mut a[..]),
        &mut scratch,
    );
    ExtendedComfort::from_rms(
        rms_difference(&cur[0], &prev[0]),
        rms_difference(&cur[1], &prev[1]),
        rms_difference(&cur[2], &prev[2]),
        rms_difference(&cur[3], &prev[3]),
    )
}

/// The ZTRS training variant of EC (`ztrs_agent.py`): the features on the full 41-state arrays of both
/// frames, then the previous frame's features 5 … 40 against the current frame's 0 … 35. Equal to
/// [`extended_comfort_from_series`] of the two [`comfort_series`]. (ZTRS itself runs this in float32
/// torch; this is the float64 computation of the conformance suite.)
pub fn extended_comfort_ztrs(
    previous: &SimulatedStates,
    current: &SimulatedStates,
) -> ExtendedComfort {
    extended_comfort_from_series(&comfort_series(previous), &comfort_series(current))
}

/// The per-trajectory EC features of the ZTRS variant, on the full 41 states: what a reward table stores
/// so that EC between any two trajectories can be evaluated later ([`extended_comfort_from_series`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComfortSeries {
    /// SG8(hypot(ax, ay)), rounded to 8 decimals, m/s².
    pub acceleration: [f64; NUM_STATES],
    /// SG15′ of `acceleration`, rounded, m/s³.
    pub jerk: [f64; NUM_STATES],
    /// SG5′ (order 2) of the unwrapped heading, rounded, rad/s.
    pub yaw_rate: [f64; NUM_STATES],
    /// SG5″ (order 2) of the unwrapped heading, rounded, rad/s².
    pub yaw_accel: [f64; NUM_STATES],
}

/// The [`ComfortSeries`] of one simulated trajectory.
pub fn comfort_series(states: &SimulatedStates) -> ComfortSeries {
    let mut series = ComfortSeries {
        acceleration: [0.0; NUM_STATES],
        jerk: [0.0; NUM_STATES],
        yaw_rate: [0.0; NUM_STATES],
        yaw_accel: [0.0; NUM_STATES],
    };
    let mut scratch = [0.0; NUM_STATES];
    ec_features(
        states,
        [
            &mut series.acceleration,
            &mut series.jerk,
            &mut series.yaw_rate,
            &mut series.yaw_accel,
        ],
        &mut scratch,
    );
    series
}

/// EC of the ZTRS variant from stored series: `previous` is the trajectory of the frame 0.5 s earlier,
/// compared from its step [`EC_OVERLAP`] on with `current`'s first [`EC_SAMPLES`] steps.
pub fn extended_comfort_from_series(
    previous: &ComfortSeries,
    current: &ComfortSeries,
) -> ExtendedComfort {
    let pair = |p: &[f64; NUM_STATES], c: &[f64; NUM_STATES]| {
        rms_difference(&c[..EC_SAMPLES], &p[EC_OVERLAP..])
    };
    ExtendedComfort::from_rms(
        pair(&previous.acceleration, &current.acceleration),
        pair(&previous.jerk, &current.jerk),
        pair(&previous.yaw_rate, &current.yaw_rate),
        pair(&previous.yaw_accel, &current.yaw_accel),
    )
}
