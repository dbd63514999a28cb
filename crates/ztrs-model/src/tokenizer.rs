//! The per-trajectory input of the trajectory tokenizer (../shared/specs/ztrs-model.md 1.3): 7 features
//! per pose, 40 poses, flattened time-major into 280 values.
//!
//! For pose t of a vocabulary row (x_t, y_t, heading_t in the rear-axle frame at t0, t = 0.1 … 4.0 s):
//! 1. x_t, 2. y_t, 3. heading_t;
//! 4. ((x_t − x_{t−1}) − [`DX_MEAN`]) / [`DX_RANGE`], 5. ((y_t − y_{t−1}) − [`DY_MEAN`]) / [`DY_RANGE`],
//!    with x_{−1} = y_{−1} = 0;
//! 6. sin heading_t, 7. cos heading_t.
//!
//! Value `t · 7 + c` of a row holds feature `c` of pose `t`. The constants are the reference's, fitted
//! there on 0.5 s steps although they are applied to 0.1 s steps (so on NAVSIM's 8192 vocabulary the
//! normalised dx lies in about [−0.72, −0.33]): a port keeps them, since trained weights expect them.
//! Arithmetic is in f32, as the reference's (the constants are the reference's f64 values rounded to f32).

use ztrs_vocab::Vocabulary;

/// Poses per trajectory.
pub const POSES: usize = 40;
/// Features per pose.
pub const FEATURES_PER_POSE: usize = 7;
/// Features per trajectory.
pub const FEATURES: usize = POSES * FEATURES_PER_POSE;

/// Mean of the per-step x difference (m) the reference normalises with.
pub const DX_MEAN: f32 = 2.950_225_591_659_546_f64 as f32;
/// Range of the per-step x difference (m): max(|max − mean|, |min − mean|).
pub const DX_RANGE: f32 = 4.525_337_456_576_86_f64 as f32;
/// Mean of the per-step y difference (m).
pub const DY_MEAN: f32 = 0.060_729_257_762_432_1_f64 as f32;
/// Range of the per-step y difference (m).
pub const DY_RANGE: f32 = 5.072_810_404_002_666_5_f64 as f32;

/// The 280 features of one trajectory of 40 (x, y, heading) poses.
pub fn trajectory_features(poses: &[[f32; 3]; POSES]) -> [f32; FEATURES] {
    let mut out = [0.0f32; FEATURES];
    let (mut px, mut py) = (0.0f32, 0.0f32);
    for (t, &[x, y, h]) in poses.iter().enumerate() {
        let f = &mut out[t * FEATURES_PER_POSE..(t + 1) * FEATURES_PER_POSE];
        f[0] = x;
        f[1] = y;
        f[2] = h;
        f[3] = ((x - px) - DX_MEAN) / DX_RANGE;
        f[4] = ((y - py) - DY_MEAN) / DY_RANGE;
        f[5] = h.sin();
        f[6] = h.cos();
        (px, py) = (x, y);
    }
    out
}

/// The features of every row of `vocabulary`: row-major `N × 280`, ready to be one `(N, 280)` tensor.
pub fn vocabulary_features(vocabulary: &Vocabulary) -> Vec<f32> {
    let mut out = Vec::with_capacity(vocabulary.len() * FEATURES);
    for row in vocabulary.trajectories() {
        out.extend_from_slice(&trajectory_features(row));
    }
    out
}
