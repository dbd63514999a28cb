//! From a planned trajectory to 41 simulated ego states: NAVSIM's pose composition and interpolation,
//! its batch LQR tracker and its kinematic bicycle model (shared/specs/epdms.md section 2, with the two
//! corrections of shared/conformance/README.md section 5.1).
//!
//! - [`compose_plan`] turns a plan in the frame of the ego rear axle at t0 into the 41 global tracker
//!   reference poses at t = 0, 0.1, …, 4.0 s (nuPlan's 3 × 3 homogeneous product, the trajectory
//!   interpolation of scipy's `interp1d`, the heading `np.unwrap` and `principal_value`).
//! - [`simulate`] fits the speed and curvature profiles of the reference once, then runs 40 steps of the
//!   LQR tracker and the kinematic bicycle model.
//!
//! Every floating-point operation follows the reference's order where it matters (composition,
//! interpolation, the per-step controller and bicycle formulas; the bicycle integrates with nuPlan's
//! `TimePoint` step 100 000 µs · 1e−6 = 0.09999999999999999 s, the tracker with 0.1 s). The two
//! least-squares profile fits are solved in a different but algebraically identical way: NAVSIM solves
//! the 40 × 40 normal equations in the unknowns (initial value, 39 derivatives) with `pinv`; here the
//! speed fit's unknowns are the 40 speeds (a banded normal matrix: tridiagonal plus a 3 × 3 corner, much
//! better conditioned than the reference's) and the curvature fit's are the initial curvature and the 39
//! offsets from it (an arrowhead matrix around a tridiagonal block), both solved in O(n). On the
//! conformance suite this agrees with the reference to about 1e−12 (positions to an ulp of their
//! magnitude), and with a dense Cholesky solve of NAVSIM's own normal equations to about 1e−12 on all
//! 8192 vocabulary entries; on the plans the suite flags as ill-conditioned the reference itself moves
//! more than that under rounding-level perturbations.
//!
//! The simulator allocates nothing and costs a few microseconds per trajectory.

use crate::{DT, NUM_STATES, SimulatedStates, State};
use std::f64::consts::PI;
use ztrs_scene::{Pose, normalize_angle, principal_value};

/// Number of pose displacements of a reference (M in the spec).
const M: usize = NUM_STATES - 1;
/// The simulation step in µs (`TimePoint` arithmetic of the reference).
const STEP_US: i64 = 100_000;
/// The step the bicycle model integrates with: nuPlan's `TimePoint.time_s` = µs · 1e−6, which is
/// 0.09999999999999999, one ulp below the tracker's 0.1.
const DT_BICYCLE: f64 = STEP_US as f64 * 1e-6;

/// Pacifica wheel base, m.
const WHEEL_BASE: f64 = 3.089;
/// Steering angle limit of the bicycle model, rad.
const MAX_STEERING_ANGLE: f64 = PI / 3.0;
/// Low-pass time constant of the acceleration, s.
const ACCEL_TIME_CONSTANT: f64 = 0.2;
/// Low-pass time constant of the steering angle, s.
const STEERING_ANGLE_TIME_CONSTANT: f64 = 0.05;

/// LQR lookahead, steps.
const TRACKING_HORIZON: usize = 10;
/// Speed fit regulariser weight (NAVSIM calls it the jerk penalty).
const JERK_PENALTY: f64 = 1e-4;
/// Curvature fit regulariser weight on the curvature rate.
const CURVATURE_RATE_PENALTY: f64 = 1e-2;
/// Curvature fit regulariser weight on the initial curvature.
const INITIAL_CURVATURE_PENALTY: f64 = 1e-10;
/// Below this speed (current and reference) the stopping P controller replaces the LQR, m/s.
const STOPPING_VELOCITY: f64 = 0.2;
/// Gain of the stopping P controller.
const STOPPING_PROPORTIONAL_GAIN: f64 = 0.5;
/// Longitudinal LQR weights.
const Q_LONGITUDINAL: f64 = 10.0;
const R_LONGITUDINAL: f64 = 1.0;
/// Lateral LQR weights: lateral error, heading error (the steering-angle weight is 0).
const Q_LATERAL_ERROR: f64 = 1.0;
const Q_HEADING_ERROR: f64 = 10.0;
const Q_STEERING_ANGLE: f64 = 0.0;
const R_LATERAL: f64 = 1.0;

/// The 41 global tracker reference poses (pose 0 = `ego`) of a plan given in the frame of the ego rear
/// axle at t0, one pose every `interval_s` seconds from t0 + `interval_s` on (0.1 s for the vocabulary,
/// 0.5 s for NAVSIM's default agent output).
///
/// Exactly NAVSIM's `transform_trajectory` + `get_trajectory_as_array`:
/// 1. each local pose (xr, yr, hr) is composed with the ego pose (x0, y0, h0) as nuPlan's 3 × 3
///    homogeneous product does: `x = (cos h0·xr + (−sin h0)·yr) + x0`, `y = (sin h0·xr + cos h0·yr) + y0`,
///    `h = atan2(sin h0·cos hr + cos h0·sin hr, cos h0·cos hr + (−sin h0)·sin hr)`;
/// 2. the ego pose is prepended and the headings of the N + 1 nodes are unwrapped (`np.unwrap`);
/// 3. the nodes are sampled at t0 + 0, 0.1, …, 4.0 s (clipped to the last node: a plan shorter than 4 s
///    is held at its last pose, a longer one is cut) by scipy's linear `interp1d`
///    (`slope·(t − t_lo) + y_lo` on the segment found by a left `searchsorted`), and the interpolated
///    headings are mapped to [−π, π) by `principal_value`.
///
/// At 0.1 s the samples are the nodes (up to rounding: the interpolation formula is evaluated as the
/// reference does). Times are exact integer microseconds (`interval_s` is rounded to whole µs; a value
/// that is not positive and finite is treated as 1 µs). An empty plan holds the ego pose. Non-finite
/// poses propagate as NaN; callers reject them first ([`crate::Error::NonFinitePlan`]).
pub fn compose_plan(ego: &Pose, local: &[Pose], interval_s: f64) -> [Pose; NUM_STATES] {
    let n = local.len();
    if n == 0 {
        let held = Pose::new(ego.x, ego.y, principal_value(ego.heading));
        return [held; NUM_STATES];
    }
    // `as` saturates (NaN → 0). At least 1 µs so that the node times increase; at most 1e12 µs so
    // that the integer arithmetic below cannot overflow (any interval beyond 4 s samples node 1 only).
    let interval_us = ((interval_s * 1e6).round() as i64).clamp(1, 1_000_000_000_000);
    let (s0, c0) = ego.heading.sin_cos();
    let nodes = i64::try_from(n).unwrap_or(i64::MAX);
    let end_us = interval_us.saturating_mul(nodes);

    let mut out = [Pose::new(0.0, 0.0, 0.0); NUM_STATES];
    let mut unwrap = Unwrap::new(ego.heading);
    let compose = |p: &Pose| -> (f64, f64, f64) {
        let (sr, cr) = p.heading.sin_cos();
        let x = (c0 * p.x + (-s0) * p.y) + ego.x;
        let y = (s0 * p.x + c0 * p.y) + ego.y;
        let h = (s0 * cr + c0 * sr).atan2(c0 * cr + (-s0) * sr);
        (x, y, h)
    };
    // Nodes are composed lazily and in order (the unwrap is a running sum over all earlier nodes);
    // those after the last one a sample touches are never composed.
    // Current segment [lo, hi] = nodes (k − 1, k).
    let mut lo = (ego.x, ego.y, ego.heading);
    let (hx, hy, hh) = compose(&local[0]);
    let mut hi = (hx, hy, unwrap.next(hh));
    let mut k = 1usize; // index of node `hi`
    for (i, slot) in out.iter_mut().enumerate() {
        let t = (i as i64 * STEP_US).min(end_us);
        // Left searchsorted of t in the node times (node k at k·interval), clipped to [1, n].
        let idx = ((t + interval_us - 1) / interval_us).clamp(1, nodes) as usize;
        while k < idx {
            lo = hi;
            let (x, y, h) = compose(&local[k]);
            hi = (x, y, unwrap.next(h));
            k += 1;
        }
        let t_lo = (idx as i64 - 1) * interval_us;
        let width = interval_us as f64;
        let offset = (t - t_lo) as f64;
        let x = (hi.0 - lo.0) / width * offset + lo.0;
        let y = (hi.1 - lo.1) / width * offset + lo.1;
        let h = (hi.2 - lo.2) / width * offset + lo.2;
        *slot = Pose::new(x, y, wrap_principal(h));
    }
    out
}

/// nuPlan's `principal_value`, ((a + π) mod 2π) − π, bit for bit, without the `fmod` call when
/// a + π already lies in [0, 2π) (where the floor modulo returns its argument unchanged).
#[inline]
fn wrap_principal(a: f64) -> f64 {
    let shifted = a + PI;
    if (0.0..2.0 * PI).contains(&shifted) {
        shifted - PI
    } else {
        principal_value(a)
    }
}

/// `np.unwrap` (period 2π, discontinuity π) as a running filter over a sequence of angles.
struct Unwrap {
    previous: f64,
    correction: f64,
}

impl Unwrap {
    fn new(first: f64) -> Self {
        Unwrap {
            previous: first,
            correction: 0.0,
        }
    }

    /// The unwrapped value of the next raw angle.
    fn next(&mut self, angle: f64) -> f64 {
        let dd = angle - self.previous;
        self.previous = angle;
        if dd.abs() >= PI {
            let mut ddmod = (dd + PI).rem_euclid(2.0 * PI) - PI;
            if ddmod == -PI && dd > 0.0 {
                ddmod = PI;
            }
            self.correction += ddmod - dd;
        }
        angle + self.correction
    }
}

/// Simulates the tracking of the 41 global `reference` poses from `initial` (NAVSIM's `PDMSimulator`
/// with its default `BatchLQRTracker` and `BatchKinematicBicycleModel`).
///
/// State 0 is `initial` unchanged (it keeps the logged vy, ax and ay). The speed and curvature profiles
/// are fitted once from the reference (spec 2.3 with the speed-fit penalty of conformance README 5.1);
/// then for each step i = 0 … 39 the LQR command (spec 2.4: stopping P controller, or longitudinal
/// one-step LQR plus the lateral LQR over a 10-step lookahead) drives the bicycle model (spec 2.5) from
/// state i to state i + 1. Only x, y and heading of the reference are used.
pub fn simulate(initial: &State, reference: &[Pose; NUM_STATES]) -> SimulatedStates {
    let profiles = Profiles::fit(reference);
    track(initial, reference, &profiles)
}

/// Speed and curvature profiles of a reference, 40 values each (k = 0 … 39).
#[derive(Clone, Copy, Debug)]
struct Profiles {
    /// sin and cos of the reference headings 0 … 39 (shared by the fits and the tracker).
    sin_h: [f64; M],
    cos_h: [f64; M],
    /// Fitted speed v_k, m/s.
    velocity: [f64; M],
    /// Fitted curvature κ_k, 1/m.
    curvature: [f64; M],
}

impl Profiles {
    /// Both least-squares fits of NAVSIM's `get_velocity_curvature_profiles_with_derivatives_from_poses`.
    fn fit(reference: &[Pose; NUM_STATES]) -> Self {
        let mut sin_h = [0.0; M];
        let mut cos_h = [0.0; M];
        for k in 0..M {
            let (s, c) = reference[k].heading.sin_cos();
            sin_h[k] = s;
            cos_h[k] = c;
        }
        let velocity = fit_velocity(reference, &sin_h, &cos_h);
        let curvature = fit_curvature(reference, &velocity);
        Profiles {
            sin_h,
            cos_h,
            velocity,
            curvature,
        }
    }
}

/// The speed fit. NAVSIM minimises ‖y − A x‖² + 1e−4·‖R x‖² over x = [v0, a_0 … a_38] with
/// v_k = v0 + dt·Σ_{j<k} a_j, prediction Δxy_k ≈ dt·v_k·(cos h_k, sin h_k), and (README 5.1) the
/// penalty Σ_{i≤36} a_i² + (a_38 − a_37)². With a_j = (v_{j+1} − v_j)/dt the same minimiser is found in
/// the unknowns v_0 … v_39, whose normal matrix is
/// diag(dt²·(c_k² + s_k²)) + (1e−4/dt²)·P, where P is the path Laplacian on v_0 … v_37 plus the outer
/// product of the second difference (v_37 − 2·v_38 + v_39): tridiagonal with a 3 × 3 corner.
fn fit_velocity(reference: &[Pose; NUM_STATES], sin_h: &[f64; M], cos_h: &[f64; M]) -> [f64; M] {
    let mu = JERK_PENALTY / (DT * DT);
    let mut d = [0.0; M];
    let mut e = [0.0; M];
    let mut f = [0.0; M];
    let mut r = [0.0; M];
    for k in 0..M {
        let ac = DT * cos_h[k];
        let asn = DT * sin_h[k];
        let dx = reference[k + 1].x - reference[k].x;
        let dy = reference[k + 1].y - reference[k].y;
        d[k] = ac * ac + asn * asn;
        r[k] = ac * dx + asn * dy;
    }
    // Path Laplacian of the first differences v_{i+1} − v_i, i = 0 … 36.
    for i in 0..M - 3 {
        d[i] += mu;
        d[i + 1] += mu;
        e[i] -= mu;
    }
    // Second difference w = e_37 − 2·e_38 + e_39: w·wᵀ.
    d[M - 3] += mu;
    d[M - 2] += 4.0 * mu;
    d[M - 1] += mu;
    e[M - 3] -= 2.0 * mu;
    e[M - 2] -= 2.0 * mu;
    f[M - 3] += mu;
    solve_banded(&d, &e, &f, &mut r);
    r
}

/// The curvature fit. NAVSIM minimises ‖Δh − A x‖² + xᵀQx over x = [κ0, κ̇_0 … κ̇_38] with
/// κ_k = κ0 + dt·Σ_{j<k} κ̇_j, prediction Δh_k ≈ v_k·dt·κ_k, Q = diag(1e−10, 1e−2, …, 1e−2).
///
/// Here the unknowns are κ0 and the offsets δ_k = κ_k − κ0 (δ_0 = 0, k = 1 … 39), with
/// κ̇_j = (δ_{j+1} − δ_j)/dt. With w_k = (v_k·dt)² and r_k = v_k·dt·Δh_k the normal matrix is an
/// arrowhead: [κ0, κ0] = Σ w_k + 1e−10, [κ0, δ_k] = w_k, and a tridiagonal block
/// T = diag(w_k) + (1e−2/dt²)·(path Laplacian with δ_0 = 0 fixed). It is solved by eliminating κ0
/// (Schur complement, two tridiagonal solves with T). Keeping κ0 as its own unknown matters: when the
/// plan barely moves, κ0 is pinned only by the 1e−10 regulariser, and a solve in the κ_k basis (where
/// it is the weak constant mode of a Laplacian) would lose about 5 more digits than the reference.
fn fit_curvature(reference: &[Pose; NUM_STATES], velocity: &[f64; M]) -> [f64; M] {
    let mu = CURVATURE_RATE_PENALTY / (DT * DT);
    let mut w = [0.0; M];
    let mut r = [0.0; M];
    for k in 0..M {
        let a = velocity[k] * DT;
        let dh = normalize_angle(reference[k + 1].heading - reference[k].heading);
        w[k] = a * a;
        r[k] = a * dh;
    }
    // Tridiagonal block on δ_1 … δ_39 (stored at indices 1 … 39): Thomas elimination with two
    // right-hand sides, p = T⁻¹·r and q = T⁻¹·w.
    let mut piv = [0.0; M];
    let mut l = [0.0; M]; // l[k] = T[k, k−1] / piv[k−1]
    let mut p = r;
    let mut q = w;
    for k in 1..M {
        let diag = w[k] + if k + 1 < M { 2.0 * mu } else { mu };
        if k == 1 {
            piv[k] = diag;
        } else {
            l[k] = -mu / piv[k - 1];
            piv[k] = diag - l[k] * -mu;
            p[k] -= l[k] * p[k - 1];
            q[k] -= l[k] * q[k - 1];
        }
    }
    p[M - 1] /= piv[M - 1];
    q[M - 1] /= piv[M - 1];
    for k in (1..M - 1).rev() {
        p[k] = (p[k] + mu * p[k + 1]) / piv[k];
        q[k] = (q[k] + mu * q[k + 1]) / piv[k];
    }
    // Schur complement for κ0.
    let mut h00 = INITIAL_CURVATURE_PENALTY;
    let mut rhs = 0.0;
    for k in 0..M {
        h00 += w[k];
        rhs += r[k];
    }
    for k in 1..M {
        h00 -= w[k] * q[k];
        rhs -= w[k] * p[k];
    }
    let kappa0 = rhs / h00;
    let mut curvature = [kappa0; M];
    for k in 1..M {
        curvature[k] = kappa0 + (p[k] - kappa0 * q[k]);
    }
    curvature
}

/// Solves S·x = r in place for a symmetric positive definite pentadiagonal S with diagonal `d`, first
/// super-diagonal `e` (S[k, k+1], last entry unused) and second super-diagonal `f` (S[k, k+2], last two
/// unused), by LDLᵀ without pivoting.
fn solve_banded(d: &[f64; M], e: &[f64; M], f: &[f64; M], r: &mut [f64; M]) {
    let mut piv = [0.0; M]; // D_k
    let mut l1 = [0.0; M]; // L[k+1, k]
    let mut l2 = [0.0; M]; // L[k+2, k]
    for k in 0..M {
        let mut dk = d[k];
        let mut ek = e[k];
        if k >= 1 {
            dk -= l1[k - 1] * l1[k - 1] * piv[k - 1];
            ek -= l2[k - 1] * l1[k - 1] * piv[k - 1];
        }
        if k >= 2 {
            dk -= l2[k - 2] * l2[k - 2] * piv[k - 2];
        }
        piv[k] = dk;
        l1[k] = ek / dk;
        l2[k] = f[k] / dk;
    }
    // Forward substitution L z = r.
    for k in 1..M {
        let mut z = r[k] - l1[k - 1] * r[k - 1];
        if k >= 2 {
            z -= l2[k - 2] * r[k - 2];
        }
        r[k] = z;
    }
    // D w = z, then Lᵀ x = w.
    for k in (0..M).rev() {
        let mut x = r[k] / piv[k];
        if k + 1 < M {
            x -= l1[k] * r[k + 1];
        }
        if k + 2 < M {
            x -= l2[k] * r[k + 2];
        }
        r[k] = x;
    }
}

/// The 40 LQR + bicycle steps from `initial` along `reference` with fitted `profiles`.
fn track(initial: &State, reference: &[Pose; NUM_STATES], profiles: &Profiles) -> SimulatedStates {
    let mut states = [*initial; NUM_STATES];
    let mut s = *initial;
    // tan of the current steering angle, carried over from the previous step's new angle.
    let mut tan_steering = s.steering_angle.tan();
    for (i, slot) in states.iter_mut().enumerate().skip(1) {
        let step = i - 1;
        let (accel_cmd, steering_rate_cmd) = lqr_command(&s, step, reference, profiles);
        s = bicycle_step(
            &s,
            tan_steering,
            accel_cmd,
            steering_rate_cmd,
            &mut tan_steering,
        );
        *slot = s;
    }
    states
}

/// `BatchLQRTracker.track_trajectory` for one proposal at step `step`: (acceleration, steering rate).
fn lqr_command(s: &State, step: usize, reference: &[Pose; NUM_STATES], p: &Profiles) -> (f64, f64) {
    let velocity = s.vx;
    let reference_idx = (step + TRACKING_HORIZON).min(M - 1);
    let reference_velocity = p.velocity[reference_idx];

    if reference_velocity <= STOPPING_VELOCITY && velocity <= STOPPING_VELOCITY {
        let accel = -STOPPING_PROPORTIONAL_GAIN * (velocity - reference_velocity);
        return (accel, 0.0);
    }

    // Longitudinal one-step LQR: B = N·dt, accel = (−1/(B·q·B + r))·B·q·(v − v_ref).
    let b_lon = TRACKING_HORIZON as f64 * DT;
    let inverse = -1.0 / (b_lon * Q_LONGITUDINAL * b_lon + R_LONGITUDINAL);
    let accel = inverse * b_lon * Q_LONGITUDINAL * ((1.0 * velocity + 0.0) - reference_velocity);

    // Lateral error state against reference pose `step`.
    let target = &reference[step];
    let x_error = s.x - target.x;
    let y_error = s.y - target.y;
    let lateral_error = -x_error * p.sin_h[step] + y_error * p.cos_h[step];
    let heading_error = normalize_angle(s.heading - target.heading);
    let steering = s.steering_angle;

    // Fold the 10 linearised steps: M_k = I with M[0,1] = v_k·dt, M[1,2] = v_k·dt/L; A ← M·A,
    // B ← M·B + [0, 0, dt], g ← M·g + [0, −v_k·κ_k·dt, 0]. A stays upper unitriangular and g[2] = 0,
    // so only a01, a02, a12, B and g0, g1 are tracked (the dropped terms are exact zeros).
    let (mut a01, mut a02, mut a12) = (0.0f64, 0.0f64, 0.0f64);
    let (mut b0, mut b1, mut b2) = (0.0f64, 0.0f64, 0.0f64);
    let (mut g0, mut g1) = (0.0f64, 0.0f64);
    let accel_dt = accel * DT;
    let mut cumulative = 0.0f64;
    for k in 0..TRACKING_HORIZON {
        if k > 0 {
            cumulative += accel_dt;
        }
        let v_k = velocity + cumulative;
        let m01 = v_k * DT;
        let m12 = v_k * DT / WHEEL_BASE;
        let kappa = p.curvature[(step + k).min(M - 1)];
        let affine = -v_k * kappa * DT;
        // Row 0 uses the old row 1, row 1 the old row 2: update row 0 first.
        a02 += m01 * a12;
        a01 += m01;
        a12 += m12;
        b0 += m01 * b1;
        b1 += m12 * b2;
        b2 += DT;
        g0 += m01 * g1;
        g1 += affine;
    }
    let e0 = ((lateral_error + a01 * heading_error) + a02 * steering) + g0;
    let e1 = normalize_angle((heading_error + a12 * steering) + g1);
    // The reference also wraps e2 = steering; its weight is exactly 0 (q2 = b2·0), so for a finite
    // steering angle q2·e2 is a zero either way and the wrap (three libm calls) is skipped.
    let e2 = steering;
    let (q0, q1, q2) = (
        b0 * Q_LATERAL_ERROR,
        b1 * Q_HEADING_ERROR,
        b2 * Q_STEERING_ANGLE,
    );
    let inv = -1.0 / (((q0 * b0 + q1 * b1) + q2 * b2) + R_LATERAL);
    let tail = (q0 * e0 + q1 * e1) + q2 * e2;
    (accel, inv * tail)
}

/// `BatchKinematicBicycleModel.propagate_state` for one state. `tan_steering` is tan(s.steering_angle);
/// tan of the new steering angle is written to `next_tan_steering`.
fn bicycle_step(
    s: &State,
    tan_steering: f64,
    accel_cmd: f64,
    steering_rate_cmd: f64,
    next_tan_steering: &mut f64,
) -> State {
    let dt = DT_BICYCLE;
    // First-order delays on the commands.
    let ideal_steering_angle = dt * steering_rate_cmd + s.steering_angle;
    let accel = dt / (dt + ACCEL_TIME_CONSTANT) * (accel_cmd - s.ax) + s.ax;
    let filtered_steering_angle = dt / (dt + STEERING_ANGLE_TIME_CONSTANT)
        * (ideal_steering_angle - s.steering_angle)
        + s.steering_angle;
    let steering_rate = (filtered_steering_angle - s.steering_angle) / dt;

    // Euler step with the old pose, speed and steering angle.
    let (sin_h, cos_h) = s.heading.sin_cos();
    let x = s.x + s.vx * cos_h * dt;
    let y = s.y + s.vx * sin_h * dt;
    let yaw_rate_old_steer = s.vx * tan_steering / WHEEL_BASE;
    let heading = wrap_principal(s.heading + yaw_rate_old_steer * dt);
    let vx = s.vx + accel * dt;
    let steering_angle =
        (s.steering_angle + steering_rate * dt).clamp(-MAX_STEERING_ANGLE, MAX_STEERING_ANGLE);
    let tan_new = steering_angle.tan();
    *next_tan_steering = tan_new;
    let yaw_rate = vx * tan_new / WHEEL_BASE;
    State {
        x,
        y,
        heading,
        vx,
        vy: 0.0,
        ax: accel,
        ay: 0.0,
        steering_angle,
        steering_rate,
        yaw_rate,
        yaw_accel: (yaw_rate - s.yaw_rate) / dt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use expect_test::expect;
    use std::path::PathBuf;
    use std::sync::OnceLock;
    use ztrs_conformance::{Case, Proposal};
    use ztrs_scene::EgoState;
    use ztrs_testkit::fixtures;
    use ztrs_vocab::Vocabulary;

    fn vocabulary() -> &'static Vocabulary {
        static VOCAB: OnceLock<Vocabulary> = OnceLock::new();
        VOCAB.get_or_init(|| {
            Vocabulary::load_npy(&fixtures().join("vocab/navsim_8192.npy")).unwrap()
        })
    }

    fn case_files(folder: &str) -> Vec<PathBuf> {
        ztrs_conformance::list_cases(&[fixtures().join("conformance").join(folder)]).unwrap()
    }

    /// A `proposals` entry's 40 local poses.
    fn plan(proposal: &Proposal) -> Vec<Pose> {
        proposal.poses(|i| vocabulary().poses(i)).unwrap()
    }

    /// Largest absolute difference over all 41 × 11 values (headings compared modulo 2π).
    fn max_error(actual: &SimulatedStates, expected: &[[f64; 11]]) -> f64 {
        errors(actual, expected).0
    }

    /// (largest absolute difference, largest difference of the non-position components, largest
    /// position difference in units of the ulp of max(|expected|, 1)).
    fn errors(actual: &SimulatedStates, expected: &[[f64; 11]]) -> (f64, f64, f64) {
        assert_eq!(expected.len(), NUM_STATES);
        let (mut worst, mut worst_other, mut worst_ulps) = (0.0f64, 0.0f64, 0.0f64);
        for (a, e) in actual.iter().zip(expected) {
            let a = a.to_array();
            for j in 0..11 {
                let d = if j == 2 {
                    normalize_angle(a[j] - e[j]).abs()
                } else {
                    (a[j] - e[j]).abs()
                };
                assert!(!d.is_nan(), "NaN state");
                worst = worst.max(d);
                if j < 2 {
                    let magnitude = e[j].abs().max(1.0);
                    let ulp = f64::from_bits(magnitude.to_bits() + 1) - magnitude;
                    worst_ulps = worst_ulps.max(d / ulp);
                } else {
                    worst_other = worst_other.max(d);
                }
            }
        }
        (worst, worst_other, worst_ulps)
    }

    /// README 6.1: 1e−6, or max(1e−6, 100·sim_sensitivity).
    fn tolerance(sim_sensitivity: Option<f64>) -> f64 {
        match sim_sensitivity {
            Some(s) if s > 1e-6 => (100.0 * s).max(1e-6),
            _ => 1e-6,
        }
    }

    fn reference_array(v: &[Pose]) -> [Pose; NUM_STATES] {
        <[Pose; NUM_STATES]>::try_from(v).unwrap()
    }

    /// Error statistics: well-conditioned (sim_sensitivity ≤ 1e−6) and flagged trajectories.
    #[derive(Default)]
    struct Stats {
        checked: usize,
        worst_well: f64,
        worst_well_at: String,
        flagged: usize,
        worst_flagged: f64,
        worst_flagged_ratio: f64,
        worst_other: f64,
        worst_other_at: String,
        worst_ulps: f64,
    }

    impl Stats {
        fn add(
            &mut self,
            what: String,
            actual: &SimulatedStates,
            expected: &[[f64; 11]],
            sim_sensitivity: Option<f64>,
        ) {
            let (error, other, ulps) = errors(actual, expected);
            let tol = tolerance(sim_sensitivity);
            assert!(
                error <= tol,
                "{what}: max error {error:e} > tolerance {tol:e} (sim_sensitivity {sim_sensitivity:?})"
            );
            self.checked += 1;
            match sim_sensitivity {
                Some(s) if s > 1e-6 => {
                    self.flagged += 1;
                    self.worst_flagged = self.worst_flagged.max(error);
                    self.worst_flagged_ratio = self.worst_flagged_ratio.max(error / s);
                }
                _ => {
                    if other > self.worst_other {
                        self.worst_other = other;
                        self.worst_other_at.clone_from(&what);
                    }
                    self.worst_ulps = self.worst_ulps.max(ulps);
                    if error > self.worst_well {
                        self.worst_well = error;
                        self.worst_well_at = what;
                    }
                }
            }
        }

        fn report(&self, name: &str) {
            println!(
                "{name}: {} trajectories; well-conditioned: max error {:e} ({}), max error outside x and y {:e} ({}), max x/y error {:.1} ulp; {} flagged ill-conditioned: max error {:e}, max error / sim_sensitivity {:.3}",
                self.checked,
                self.worst_well,
                self.worst_well_at,
                self.worst_other,
                self.worst_other_at,
                self.worst_ulps,
                self.flagged,
                self.worst_flagged,
                self.worst_flagged_ratio
            );
        }
    }

    /// NAVSIM's fits literally: dense x-space normal equations, numpy-style `pinv` (SVD, rcond 1e−15),
    /// `pinv(AᵀA + P)·Aᵀ·y`, then the profile by cumulative sums. For diagnostics only.
    fn fit_dense(reference: &[Pose; NUM_STATES]) -> Profiles {
        use nalgebra::{DMatrix, DVector};
        let mut p = Profiles::fit(reference);
        // nalgebra's SVD pseudo-inverse is not accurate enough here (residuals of 1e−8 on
        // well-conditioned matrices were seen); the Cholesky inverse is.
        let pinv = |m: &DMatrix<f64>| -> DMatrix<f64> { m.clone().cholesky().unwrap().inverse() };
        let dt2 = DT * DT;
        // Speed.
        let mut a = DMatrix::<f64>::zeros(2 * M, M);
        let mut y = DVector::<f64>::zeros(2 * M);
        for k in 0..M {
            for (row, c) in [(2 * k, p.cos_h[k]), (2 * k + 1, p.sin_h[k])] {
                a[(row, 0)] = c * DT;
                for j in 1..=k {
                    a[(row, j)] = c * dt2;
                }
            }
            y[2 * k] = reference[k + 1].x - reference[k].x;
            y[2 * k + 1] = reference[k + 1].y - reference[k].y;
        }
        let mut r = DMatrix::<f64>::zeros(M - 2, M);
        for i in 0..M - 2 {
            r[(i, i + 1)] = -1.0;
        }
        r[(M - 3, M - 1)] = 1.0;
        let normal = a.transpose() * &a + (r.transpose() * &r) * JERK_PENALTY;
        let x = (pinv(&normal) * a.transpose()) * &y;
        let mut cumsum = 0.0;
        p.velocity[0] = x[0];
        for k in 1..M {
            cumsum += x[k] * DT;
            p.velocity[k] = x[0] + cumsum;
        }
        // Curvature.
        let mut a = DMatrix::<f64>::zeros(M, M);
        let mut y = DVector::<f64>::zeros(M);
        for k in 0..M {
            a[(k, 0)] = p.velocity[k] * DT;
            for j in 1..=k {
                a[(k, j)] = p.velocity[k] * dt2;
            }
            y[k] = normalize_angle(reference[k + 1].heading - reference[k].heading);
        }
        let mut q = DMatrix::<f64>::identity(M, M) * CURVATURE_RATE_PENALTY;
        q[(0, 0)] = INITIAL_CURVATURE_PENALTY;
        let normal = a.transpose() * &a + q;
        let x = (pinv(&normal) * a.transpose()) * &y;
        let mut cumsum = 0.0;
        p.curvature[0] = x[0];
        for k in 1..M {
            cumsum += x[k] * DT;
            p.curvature[k] = x[0] + cumsum;
        }
        p
    }

    /// Banded fits vs the dense normal equations on every `step`-th vocabulary entry of the
    /// full-vocabulary case: (max difference on well-conditioned entries, max difference / sim_sensitivity
    /// on flagged ones).
    fn banded_vs_dense(step: usize) -> (f64, f64) {
        let case = ztrs_conformance::read_scene_case(
            &fixtures().join("conformance/epdms/v_fullvocab_intersection_1900.json.gz"),
        )
        .unwrap();
        let ego = case.ego.state();
        let initial = State::from_ego(&ego);
        let sensitivity = &case.expected.proposals.sim_sensitivity;
        let (mut worst_well, mut worst_ratio) = (0.0f64, 0.0f64);
        for i in (0..vocabulary().len()).step_by(step) {
            let reference = compose_plan(&ego.pose, &vocabulary().poses(i).unwrap(), 0.1);
            let banded = track(&initial, &reference, &Profiles::fit(&reference));
            let dense = track(&initial, &reference, &fit_dense(&reference));
            let dense: Vec<[f64; 11]> = dense.iter().map(State::to_array).collect();
            let error = max_error(&banded, &dense);
            let s = sensitivity[i];
            if s > 1e-6 {
                worst_ratio = worst_ratio.max(error / s);
            } else {
                worst_well = worst_well.max(error);
            }
        }
        (worst_well, worst_ratio)
    }

    #[test]
    fn banded_fits_agree_with_dense_normal_equations() {
        let (well, ratio) = banded_vs_dense(37);
        println!(
            "banded vs dense fits (every 37th vocabulary entry): well-conditioned max {well:e}, flagged max error / sim_sensitivity {ratio:.2e}"
        );
        assert!(well < 1e-9, "{well:e}");
        assert!(ratio < 1.0, "{ratio:e}");
    }

    #[test]
    fn conformance_scene_cases_simulated_states() {
        let files = case_files("epdms");
        expect!["148"].assert_eq(&files.len().to_string());
        let mut stats = Stats::default();
        for path in &files {
            let case = ztrs_conformance::read_scene_case(path).unwrap();
            let id = case.case_id.as_str();
            let ego = case.ego.state();
            let initial = State::from_ego(&ego);
            let expected = &case.expected;

            let poses: Vec<Pose> = case
                .reference_plan
                .poses
                .iter()
                .map(|p| Pose::new(p[0], p[1], p[2]))
                .collect();
            let reference = reference_array(&poses);
            let simulated = simulate(&initial, &reference);
            assert_eq!(simulated[0], initial);
            let sensitivity = Some(expected.reference_plan.sim_sensitivity);
            stats.add(
                format!("{id} reference"),
                &simulated,
                &expected.reference_plan.simulated_states,
                sensitivity,
            );

            for (index, listed_states) in expected.simulated_states.iter() {
                let local = plan(&case.proposals[index]);
                let simulated = simulate(&initial, &compose_plan(&ego.pose, &local, 0.1));
                let sensitivity = Some(expected.proposals.sim_sensitivity[index]);
                stats.add(
                    format!("{id} proposal {index}"),
                    &simulated,
                    listed_states,
                    sensitivity,
                );
            }
        }
        stats.report("scene cases");
        assert!(
            stats.worst_well < 1e-9,
            "well-conditioned error {:e}",
            stats.worst_well
        );
    }

    #[test]
    fn conformance_ec_cases_simulated_states() {
        let files = case_files("epdms-ec");
        expect!["30"].assert_eq(&files.len().to_string());
        let mut stats = Stats::default();
        for path in &files {
            let Case::Ec(case) = ztrs_conformance::read_case(path).unwrap() else {
                panic!("{}: not an EC case", path.display());
            };
            let id = case.case_id.as_str();

            let previous = &case.previous;
            let ego = previous.ego.state();
            let simulated = simulate(
                &State::from_ego(&ego),
                &compose_plan(&ego.pose, &plan(&previous.plan), 0.1),
            );
            stats.add(
                format!("{id} previous"),
                &simulated,
                &previous.simulated_states,
                None,
            );

            let current = &case.current;
            let ego = current.ego.state();
            let expected = &case.expected.current_simulated_states;
            assert_eq!(current.proposals.len(), expected.len());
            for (i, (proposal, expected)) in current.proposals.iter().zip(expected).enumerate() {
                let simulated = simulate(
                    &State::from_ego(&ego),
                    &compose_plan(&ego.pose, &plan(proposal), 0.1),
                );
                stats.add(format!("{id} current {i}"), &simulated, expected, None);
            }
        }
        stats.report("EC cases");
        assert!(stats.worst_well < 1e-9, "error {:e}", stats.worst_well);
    }

    /// Asserts `actual` rounds to the printed `golden` value (half a unit of its last decimal).
    fn assert_printed(what: &str, actual: f64, golden: &str) {
        let decimals = golden.split('.').nth(1).map_or(0, str::len);
        let tol = 0.5 * 10f64.powi(-i32::try_from(decimals).unwrap()) + 1e-12;
        let value: f64 = golden.parse().unwrap();
        assert!(
            (actual - value).abs() <= tol,
            "{what}: {actual} is not {golden}"
        );
    }

    fn golden_ego() -> EgoState {
        EgoState {
            pose: Pose::new(0.0, 0.0, 0.0),
            vx: 8.0,
            vy: 0.0,
            ax: 0.0,
            ay: 0.0,
        }
    }

    #[test]
    fn golden_straight_6_mps_plan_at_half_second_poses() {
        let ego = golden_ego();
        let plan: Vec<Pose> = (1..=8)
            .map(|k| Pose::new(3.0 * f64::from(k), 0.0, 0.0))
            .collect();
        let reference = compose_plan(&ego.pose, &plan, 0.5);
        // The 0.5 s poses are interpolated linearly: 0.6 m per 0.1 s.
        for (i, p) in reference.iter().enumerate() {
            assert!(
                (p.x - 0.6 * i as f64).abs() < 1e-12 && p.y == 0.0 && p.heading == 0.0,
                "{i}: {p:?}"
            );
        }
        let states = simulate(&State::from_ego(&ego), &reference);
        let golden = [
            (10, "7.5035", "6.8423", "-1.0454"),
            (20, "14.0155", "6.2345", "-0.3341"),
            (30, "20.1531", "6.0603", "-0.0887"),
            (40, "26.1882", "6.0152", "-0.0225"),
        ];
        for (i, x, vx, ax) in golden {
            let s = &states[i];
            assert_printed(&format!("x[{i}]"), s.x, x);
            assert_printed(&format!("vx[{i}]"), s.vx, vx);
            assert_printed(&format!("ax[{i}]"), s.ax, ax);
            assert_eq!((s.y, s.heading), (0.0, 0.0));
        }
    }

    #[test]
    fn golden_left_arc_radius_40_at_8_mps() {
        let ego = golden_ego();
        let plan: Vec<Pose> = (1..=8)
            .map(|k| {
                let theta = 4.0 * f64::from(k) / 40.0;
                Pose::new(40.0 * theta.sin(), 40.0 * (1.0 - theta.cos()), theta)
            })
            .collect();
        let states = simulate(&State::from_ego(&ego), &compose_plan(&ego.pose, &plan, 0.5));
        // [x, y, h, vx, ax, δ, δ̇, ω]
        let golden = [
            (
                1,
                [
                    "0.8", "0.0", "0.0", "7.99972", "-0.00281", "0.01324", "0.13244", "0.0343",
                ],
            ),
            (
                10,
                [
                    "7.9859", "0.3159", "0.14143", "7.99599", "-0.00329", "0.10631", "0.06259",
                    "0.27624",
                ],
            ),
            (
                20,
                [
                    "15.65091", "2.47931", "0.44146", "7.99392", "-0.00086", "0.10886", "-0.03649",
                    "0.28283",
                ],
            ),
            (
                40,
                [
                    "28.34292", "12.04871", "0.81356", "7.99369", "0.00017", "0.05365", "0.01021",
                    "0.13896",
                ],
            ),
        ];
        for (i, values) in golden {
            let s = &states[i];
            let actual = [
                s.x,
                s.y,
                s.heading,
                s.vx,
                s.ax,
                s.steering_angle,
                s.steering_rate,
                s.yaw_rate,
            ];
            for (j, (a, g)) in actual.iter().zip(values).enumerate() {
                assert_printed(&format!("state {i} value {j}"), *a, g);
            }
        }
    }

    #[test]
    fn golden_vocabulary_entry_0() {
        let ego = golden_ego();
        let plan = vocabulary().poses(0).unwrap();
        let states = simulate(&State::from_ego(&ego), &compose_plan(&ego.pose, &plan, 0.1));
        assert_printed("x[40]", states[40].x, "25.6239");
    }

    #[test]
    fn vocabulary_plan_is_taken_as_is() {
        let ego = Pose::new(580_020.831_81, 4_418_076.295_297, 2.963_445);
        let plan = vocabulary().poses(1000).unwrap();
        let reference = compose_plan(&ego, &plan, 0.1);
        assert_eq!(reference[0], Pose::new(ego.x, ego.y, ego.heading));
        let (s0, c0) = ego.heading.sin_cos();
        for (k, p) in plan.iter().enumerate() {
            let r = &reference[k + 1];
            assert_eq!(r.x, (c0 * p.x + (-s0) * p.y) + ego.x);
            assert_eq!(r.y, (s0 * p.x + c0 * p.y) + ego.y);
            assert!((r.heading - principal_value(ego.heading + p.heading)).abs() < 1e-12);
        }
        // Longer plans are cut at 4 s.
        let mut long = plan.to_vec();
        long.extend_from_slice(&plan);
        assert_eq!(compose_plan(&ego, &long, 0.1), reference);
    }

    #[test]
    fn short_plan_is_held_at_its_last_pose() {
        let ego = golden_ego();
        // 2 s at 8 m/s, as 4 poses at 0.5 s and as 20 poses at 0.1 s.
        let coarse: Vec<Pose> = (1..=4)
            .map(|k| Pose::new(4.0 * f64::from(k), 0.0, 0.0))
            .collect();
        let fine: Vec<Pose> = (1..=20)
            .map(|k| Pose::new(0.8 * f64::from(k), 0.0, 0.0))
            .collect();
        for (plan, interval) in [(coarse, 0.5), (fine, 0.1)] {
            let reference = compose_plan(&ego.pose, &plan, interval);
            for (i, p) in reference.iter().enumerate() {
                let x = if i <= 20 { 0.8 * i as f64 } else { 16.0 };
                assert!(
                    (p.x - x).abs() < 1e-12 && p.y == 0.0 && p.heading == 0.0,
                    "{i}: {p:?}"
                );
            }
            assert!(reference[20..].iter().all(|p| *p == reference[40]));
            // Tracked, then braked (spec 7: "braked to 0.25 m/s at 4 s").
            let states = simulate(&State::from_ego(&ego), &reference);
            assert_printed("vx[40]", states[40].vx, "0.25");
            assert!(states[40].x < 16.0 + 2.588);
        }
        // An empty plan holds the ego pose.
        assert_eq!(compose_plan(&ego.pose, &[], 0.1), [ego.pose; NUM_STATES]);
    }

    #[test]
    fn other_intervals_are_interpolated_and_odd_ones_do_not_panic() {
        let ego = Pose::new(100.0, 200.0, 0.3);
        // 0.05 s poses: the samples are every second node.
        let fine: Vec<Pose> = (1..=80)
            .map(|k| {
                Pose::new(
                    0.4 * f64::from(k),
                    0.01 * f64::from(k),
                    0.002 * f64::from(k),
                )
            })
            .collect();
        let even: Vec<Pose> = fine.iter().skip(1).step_by(2).copied().collect();
        let a = compose_plan(&ego, &fine, 0.05);
        let b = compose_plan(&ego, &even, 0.1);
        for (p, q) in a.iter().zip(&b) {
            assert!(
                (p.x - q.x).abs() < 1e-12
                    && (p.y - q.y).abs() < 1e-12
                    && (p.heading - q.heading).abs() < 1e-14
            );
        }
        // 0.3 s poses along a line: linear in time.
        let line: Vec<Pose> = (1..=10)
            .map(|k| Pose::new(3.0 * f64::from(k), 0.0, 0.0))
            .collect();
        let c = compose_plan(&Pose::new(0.0, 0.0, 0.0), &line, 0.3);
        for (i, p) in c.iter().enumerate() {
            assert!((p.x - (i as f64).min(30.0)).abs() < 1e-12, "{i}: {p:?}");
        }
        for interval in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e30] {
            let r = compose_plan(&ego, &line, interval);
            assert!(r.iter().all(Pose::is_finite));
        }
    }

    #[test]
    fn standing_plan_brakes_a_moving_ego() {
        // Spec 7: "about 8 → 0.09 m/s over 4 s from 8 m/s".
        let ego = golden_ego();
        let states = simulate(
            &State::from_ego(&ego),
            &compose_plan(&ego.pose, &[Pose::new(0.0, 0.0, 0.0); 40], 0.1),
        );
        assert_printed("vx[40]", states[40].vx, "0.09");
    }

    #[test]
    fn headings_are_unwrapped_before_interpolation() {
        // The plan turns left through ±π: the interpolated headings must go the short way round.
        let ego = Pose::new(10.0, -5.0, PI - 0.05);
        let plan: Vec<Pose> = (1..=8)
            .map(|k| Pose::new(2.0 * f64::from(k), 0.0, 0.04 * f64::from(k)))
            .collect();
        let reference = compose_plan(&ego, &plan, 0.5);
        for (i, p) in reference.iter().enumerate() {
            let expected = principal_value(PI - 0.05 + 0.008 * i as f64);
            assert!((-PI..PI).contains(&p.heading), "{i}: {}", p.heading);
            assert!(
                normalize_angle(p.heading - expected).abs() < 1e-9,
                "{i}: {} vs {expected}",
                p.heading
            );
        }
        assert!(reference[6].heading > 3.0 && reference[7].heading < -3.0);
    }

    #[test]
    fn steering_saturates_for_an_aggressive_plan() {
        // A U-turn of radius 2 m at 8 m/s.
        let ego = golden_ego();
        let plan: Vec<Pose> = (1..=40)
            .map(|k| {
                let theta = (0.8 * f64::from(k) / 2.0).min(PI);
                Pose::new(2.0 * theta.sin(), 2.0 * (1.0 - theta.cos()), theta)
            })
            .collect();
        let states = simulate(&State::from_ego(&ego), &compose_plan(&ego.pose, &plan, 0.1));
        assert!(
            states
                .iter()
                .all(|s| s.steering_angle.abs() <= MAX_STEERING_ANGLE)
        );
        let saturated = states
            .iter()
            .filter(|s| s.steering_angle == MAX_STEERING_ANGLE)
            .count();
        assert!(saturated > 0, "never saturated");
        // Saturated steps keep the clipped angle: yaw rate = v·tan(π/3)/L.
        let s = states
            .iter()
            .find(|s| s.steering_angle == MAX_STEERING_ANGLE)
            .unwrap();
        assert_eq!(s.yaw_rate, s.vx * MAX_STEERING_ANGLE.tan() / WHEEL_BASE);
    }

    #[test]
    fn stopping_controller_keeps_a_standing_ego_standing() {
        let ego = EgoState {
            pose: Pose::new(331_000.5, 4_100_000.25, -2.5),
            vx: 0.0,
            vy: 0.0,
            ax: 0.0,
            ay: 0.0,
        };
        let initial = State::from_ego(&ego);
        let states = simulate(
            &initial,
            &compose_plan(&ego.pose, &[Pose::new(0.0, 0.0, 0.0); 40], 0.1),
        );
        assert_eq!(states[0], initial);
        for s in &states[1..] {
            assert_eq!(
                (s.x, s.y, s.heading),
                (ego.pose.x, ego.pose.y, principal_value(ego.pose.heading))
            );
            assert_eq!(
                (
                    s.vx,
                    s.ax,
                    s.steering_angle,
                    s.steering_rate,
                    s.yaw_rate,
                    s.yaw_accel
                ),
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            );
        }

        // A creeping ego (0.1 m/s ≤ 0.2) with a standing plan: P control on the speed, no steering.
        let creeping = State { vx: 0.1, ..initial };
        let states = simulate(
            &creeping,
            &compose_plan(&ego.pose, &[Pose::new(0.0, 0.0, 0.0); 40], 0.1),
        );
        let accel_cmd = -STOPPING_PROPORTIONAL_GAIN * (0.1 - 0.0);
        assert_eq!(
            states[1].ax,
            DT_BICYCLE / (DT_BICYCLE + ACCEL_TIME_CONSTANT) * accel_cmd
        );
        assert!(
            states
                .iter()
                .all(|s| s.steering_angle == 0.0 && s.steering_rate == 0.0)
        );
        assert!(
            states
                .windows(2)
                .all(|w| w[1].vx < w[0].vx && w[1].vx > 0.0)
        );
    }

    #[test]
    fn state_zero_is_the_initial_state_unchanged() {
        let initial = State {
            x: 1.0,
            y: 2.0,
            heading: PI + 1e-6,
            vx: 5.0,
            vy: 0.3,
            ax: -0.4,
            ay: 0.2,
            ..State::default()
        };
        let plan: Vec<Pose> = (1..=40)
            .map(|k| Pose::new(0.5 * f64::from(k), 0.0, 0.0))
            .collect();
        let states = simulate(&initial, &compose_plan(&initial.pose(), &plan, 0.1));
        assert_eq!(states[0], initial);
        assert!(
            states[1..]
                .iter()
                .all(|s| s.vy == 0.0 && s.ay == 0.0 && (-PI..PI).contains(&s.heading))
        );
    }

    #[test]
    fn wheel_base_is_pacifica() {
        assert_eq!(
            WHEEL_BASE,
            ztrs_scene::VehicleParameters::pacifica().wheel_base
        );
        assert_eq!(DT_BICYCLE, 0.09999999999999999);
    }
}
