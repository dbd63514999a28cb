//! The `compact` comfort encoding: 25 bytes per feature, 100 bytes per entry (the exact series take 576
//! as `fixed_i32`), with a stored bound that keeps every EC verdict exact.
//!
//! One feature of one entry (36 samples x₀ … x₃₅) is a closed-loop predictive code:
//!
//! ```text
//! byte 0       predictor: 0 = the base, 1 = the previous reconstructed sample, 2 = the line through
//!              the previous two (r[t−1] + (r[t−1] − r[t−2]))
//! bytes 1..3   base, f16          bytes 3..5   step q, f16
//! bytes 5..7   bound e, f16, rounded up: e ≥ RMS(r − x), the reconstruction's RMS error
//! bytes 7..25  36 signed 4-bit codes c[t] ∈ [−8, 7], two per byte, low nibble first
//! reconstruction: r[t] = prediction(t) + q · c[t], in f64 (the encoder runs the decoder's arithmetic,
//! so the decoded samples are exactly the encoder's r)
//! ```
//!
//! The encoder takes the predictor with the smallest open-loop residuals on the exact samples, tries
//! three steps for it and keeps the one with the smallest RMS error; `e` is that error, rounded up.
//!
//! **Why a verdict stays exact.** EC compares ρ = RMS(c − p) of each feature with an inclusive
//! threshold τ (c this entry's series, p the previous frame's). By the triangle inequality of the RMS
//! norm, |RMS(r − p) − RMS(c − p)| ≤ RMS(r − c) ≤ e. So a feature is decided from the code alone when
//! RMS(r − p) + e + [`VERDICT_MARGIN`] ≤ τ (within) or RMS(r − p) − e − margin > τ (broken); the margin
//! (1e−9) covers the floating-point rounding of both RMS computations, which is below 1e−13 here. EC is
//! decided when a feature is surely broken or all four are surely within; otherwise the verdict is
//! [`EcVerdict::Undecided`] and the caller recomputes the entry's exact series by simulating that one
//! trajectory ([`crate::compute::entry_comfort`]) — which gives the verdict the exact series give.
//!
//! What this module does not do: simulate (that is `ztrs-epdms`), or lay out blocks ([`crate::format`]).

use half::f16;
use ztrs_epdms::NUM_STATES;
use ztrs_epdms::comfort::{
    ComfortSeries, EC_MAX_RMS_ACCELERATION, EC_MAX_RMS_JERK, EC_MAX_RMS_YAW_ACCEL,
    EC_MAX_RMS_YAW_RATE, EC_OVERLAP, EC_SAMPLES, rms_difference,
};

/// Bytes of one feature of one entry.
pub const FEATURE_BYTES: usize = 25;
/// Bytes of one entry (four features).
pub const ENTRY_BYTES: usize = 4 * FEATURE_BYTES;
/// Slack added to the stored bound when a verdict is decided from the code (see the module doc).
pub const VERDICT_MARGIN: f64 = 1e-9;
/// EC's thresholds, in [`crate::format::COMFORT_FEATURES`] order.
pub const THRESHOLDS: [f64; 4] = [
    EC_MAX_RMS_ACCELERATION,
    EC_MAX_RMS_JERK,
    EC_MAX_RMS_YAW_RATE,
    EC_MAX_RMS_YAW_ACCEL,
];

const SAMPLES: usize = EC_SAMPLES;
/// Steps tried for the chosen predictor, as multiples of (largest open-loop residual) / 7.
const STEP_FACTORS: [f64; 3] = [0.6, 0.8, 1.0];

/// EC of one entry as far as its code decides it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EcVerdict {
    /// Every feature is surely within its threshold.
    Comfortable,
    /// A feature surely breaks its threshold.
    Uncomfortable,
    /// A feature lies within the bound of its threshold: recompute the exact series.
    Undecided,
}

fn prediction(predictor: u8, r: &[f64; SAMPLES], t: usize, base: f64) -> f64 {
    match (predictor, t) {
        (0, _) | (_, 0) => base,
        (1, _) | (2, 1) => r[t - 1],
        _ => r[t - 1] + (r[t - 1] - r[t - 2]),
    }
}

/// Runs the code (the decoder's arithmetic) for `M` steps at once (independent chains, so that they
/// overlap in the processor): the reconstructions and, if `x` is given, the codes that track it.
fn run<const M: usize>(
    predictor: u8,
    base: f64,
    steps: [f64; M],
    x: Option<&[f64; SAMPLES]>,
    codes: &mut [[i8; SAMPLES]; M],
) -> [[f64; SAMPLES]; M] {
    let mut r = [[0.0; SAMPLES]; M];
    let inverse = steps.map(|q| if q > 0.0 { 1.0 / q } else { 0.0 });
    for t in 0..SAMPLES {
        for m in 0..M {
            let p = prediction(predictor, &r[m], t, base);
            if let Some(x) = x {
                // Nearest code, halves up: the clamped value shifted to [0.5, 15.5] and truncated (a
                // libm-free rounding; any fixed rule works, the decoder only reads the codes).
                codes[m][t] = (((x[t] - p) * inverse[m]).clamp(-8.0, 7.0) + 8.5) as i8 - 8;
            }
            r[m][t] = p + steps[m] * f64::from(codes[m][t]);
        }
    }
    r
}

fn rms_error(r: &[f64; SAMPLES], x: &[f64; SAMPLES]) -> f64 {
    let sum: f64 = r.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
    (sum / SAMPLES as f64).sqrt()
}

/// `x` (≥ 0) as f16, rounded towards +∞ (∞ beyond the f16 range or for NaN).
fn f16_up(x: f64) -> f16 {
    if x.is_nan() || x > f64::from(f16::MAX) {
        return f16::INFINITY;
    }
    let h = f16::from_f64(x.max(0.0));
    if h.to_f64() >= x {
        h
    } else {
        f16::from_bits(h.to_bits() + 1)
    }
}

/// Encodes one feature; `None` when a sample is not finite.
pub fn encode_feature(x: &[f64; SAMPLES]) -> Option<[u8; FEATURE_BYTES]> {
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    // The predictor whose open-loop residuals on the exact samples are smallest (the lowest order on
    // ties) sizes the steps tried.
    let mut chosen: Option<(f64, u8, f16)> = None;
    for predictor in 0..=2u8 {
        let base = f16::from_f64(if predictor == 0 {
            0.5 * (lo + hi)
        } else {
            x[0]
        });
        if !base.is_finite() {
            continue;
        }
        let mut largest = 0.0f64;
        for t in 0..SAMPLES {
            largest = largest.max((x[t] - prediction(predictor, x, t, base.to_f64())).abs());
        }
        if chosen.is_none_or(|c| largest < c.0) {
            chosen = Some((largest, predictor, base));
        }
    }
    let (largest, predictor, base) = chosen?;
    let steps = STEP_FACTORS.map(|f| f16::from_f64((largest / 7.0 * f).min(f64::from(f16::MAX))));
    let mut codes = [[0i8; SAMPLES]; STEP_FACTORS.len()];
    let r = run(
        predictor,
        base.to_f64(),
        steps.map(f16::to_f64),
        Some(x),
        &mut codes,
    );
    let mut best: Option<(f64, f16, [i8; SAMPLES])> = None;
    for ((r, step), codes) in r.iter().zip(steps).zip(codes) {
        let error = rms_error(r, x);
        if best.as_ref().is_none_or(|b| error < b.0) {
            best = Some((error, step, codes));
        }
    }
    let (error, step, codes) = best?;
    let mut out = [0u8; FEATURE_BYTES];
    out[0] = predictor;
    out[1..3].copy_from_slice(&base.to_bits().to_le_bytes());
    out[3..5].copy_from_slice(&step.to_bits().to_le_bytes());
    // Rounded up twice: the f64 sum's own rounding, then to f16.
    out[5..7].copy_from_slice(&f16_up(error * (1.0 + 1e-12)).to_bits().to_le_bytes());
    for (t, &c) in codes.iter().enumerate() {
        out[7 + t / 2] |= ((c as u8) & 0x0f) << (4 * (t % 2));
    }
    Some(out)
}

/// Decodes one feature: its reconstruction and the bound e of its RMS error. A predictor other than
/// 0, 1, 2 decodes as the base (only a corrupt block has one; checksums refuse those).
pub fn decode_feature(bytes: &[u8; FEATURE_BYTES]) -> ([f64; SAMPLES], f64) {
    let half = |at: usize| f16::from_bits(u16::from_le_bytes([bytes[at], bytes[at + 1]])).to_f64();
    let mut codes = [0i8; SAMPLES];
    for (t, c) in codes.iter_mut().enumerate() {
        let nibble = (bytes[7 + t / 2] >> (4 * (t % 2))) & 0x0f;
        // Sign-extend the 4-bit code.
        *c = ((nibble << 4) as i8) >> 4;
    }
    let predictor = if bytes[0] <= 2 { bytes[0] } else { 0 };
    let [r] = run(predictor, half(1), [half(3)], None, &mut [codes]);
    (r, half(5))
}

/// The verdict of one entry from its code (four features of [`FEATURE_BYTES`] each) against the
/// previous frame's `previous` (its steps 5 … 40 against the entry's 0 … 35).
pub fn verdict(entry: &[u8; ENTRY_BYTES], previous: &ComfortSeries) -> EcVerdict {
    let previous = [
        &previous.acceleration,
        &previous.jerk,
        &previous.yaw_rate,
        &previous.yaw_accel,
    ];
    let mut undecided = false;
    for (f, (p, threshold)) in previous.iter().zip(THRESHOLDS).enumerate() {
        let mut bytes = [0u8; FEATURE_BYTES];
        bytes.copy_from_slice(&entry[f * FEATURE_BYTES..(f + 1) * FEATURE_BYTES]);
        let (r, bound) = decode_feature(&bytes);
        // The metric's own RMS (its summation order): one implementation decides both sides.
        let rms = rms_difference(&r, &p[EC_OVERLAP..NUM_STATES]);
        if rms - bound - VERDICT_MARGIN > threshold {
            return EcVerdict::Uncomfortable;
        }
        // A NaN RMS (never for finite series) is undecided as well.
        let surely_within = (rms + bound + VERDICT_MARGIN).partial_cmp(&threshold);
        if !matches!(
            surely_within,
            Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
        ) {
            undecided = true;
        }
    }
    if undecided {
        EcVerdict::Undecided
    } else {
        EcVerdict::Comfortable
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smooth(t: usize) -> f64 {
        let s = t as f64 * 0.1;
        ztrs_epdms::comfort::round8(1.3 * (0.9 * s).sin() + 0.2 * s)
    }

    #[test]
    fn bound_covers_the_error_and_decoding_repeats_the_encoder() {
        let series: Vec<[f64; SAMPLES]> = vec![
            std::array::from_fn(smooth),
            [0.0; SAMPLES],
            [-3.25; SAMPLES],
            std::array::from_fn(|t| if t % 7 == 0 { 21.5 } else { -0.4 * t as f64 }),
            std::array::from_fn(|t| 1e-6 * t as f64),
        ];
        for x in &series {
            let code = encode_feature(x).unwrap();
            let (r, bound) = decode_feature(&code);
            assert!(rms_error(&r, x) <= bound, "{x:?}");
            assert_eq!(decode_feature(&code), (r, bound));
        }
        // Constant and zero series are exact.
        assert_eq!(decode_feature(&encode_feature(&series[1]).unwrap()).1, 0.0);
        // A smooth series is much finer than its range / 16.
        let (r, bound) = decode_feature(&encode_feature(&series[0]).unwrap());
        assert!(bound < 0.02, "bound {bound}");
        assert!(rms_error(&r, &series[0]) <= bound);
        assert!(encode_feature(&[f64::NAN; SAMPLES]).is_none());
    }

    #[test]
    fn f16_up_never_rounds_down() {
        for x in [0.0, 1e-9, 3.3e-5, 0.1, 0.7, 1.0 / 3.0, 1000.1, 65504.0, 7e4] {
            let h = f16_up(x);
            assert!(h.to_f64() >= x, "{x}");
        }
        assert_eq!(f16_up(f64::NAN), f16::INFINITY);
    }
}
