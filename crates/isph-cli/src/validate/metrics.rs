//! Pure metric functions on time series `(t, y)` sorted by `t`, used by the validation suite.
//!
//! Every function works in whatever units the series carry (seconds or t*, pascals or p*); the
//! callers normalise first. Functions that cannot be evaluated (an empty window, no crossing)
//! return `None` rather than a made-up number.

use crate::reference::interpolate;
use isph::math::Real;

/// The points of `series` with `t0 ≤ t ≤ t1`.
pub fn window(series: &[(Real, Real)], t0: Real, t1: Real) -> Vec<(Real, Real)> {
    series
        .iter()
        .copied()
        .filter(|&(t, _)| t >= t0 && t <= t1)
        .collect()
}

/// Time-weighted mean of `y` over `[t0, t1]`: the trapezoidal integral of the linear interpolant
/// divided by the duration, with the end points interpolated. `None` if the series does not
/// cover `[t0, t1]` or the window is empty (`t1 ≤ t0`).
///
/// Irregularly digitised curves and uniformly sampled runs are averaged the same way.
pub fn time_mean(series: &[(Real, Real)], t0: Real, t1: Real) -> Option<Real> {
    if t1 <= t0 {
        return None;
    }
    let mut points = vec![(t0, interpolate(series, t0)?)];
    points.extend(series.iter().copied().filter(|&(t, _)| t > t0 && t < t1));
    points.push((t1, interpolate(series, t1)?));
    let integral: Real = points
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    Some(integral / (t1 - t0))
}

/// Centred moving average with a window of `width` (in units of t): at each point, the mean of
/// the samples with `|t_j − t_i| ≤ width/2`. Only points whose whole window lies inside the
/// series are returned, so the ends are not biased by a one-sided window.
pub fn moving_average(series: &[(Real, Real)], width: Real) -> Vec<(Real, Real)> {
    let (Some(first), Some(last)) = (series.first(), series.last()) else {
        return Vec::new();
    };
    let half = 0.5 * width;
    let eps = 1e-9 * width.abs().max(Real::MIN_POSITIVE);
    let (mut lo, mut hi, mut sum) = (0, 0, 0.0);
    let mut out = Vec::new();
    for &(t, _) in series {
        while hi < series.len() && series[hi].0 <= t + half + eps {
            sum += series[hi].1;
            hi += 1;
        }
        while series[lo].0 < t - half - eps {
            sum -= series[lo].1;
            lo += 1;
        }
        if t - half >= first.0 - eps && t + half <= last.0 + eps {
            out.push((t, sum / (hi - lo) as Real));
        }
    }
    out
}

/// Pressure noise: the RMS of `y − moving_average(y, width)` over the samples with
/// `t0 ≤ t ≤ t1` (the moving average over the whole series, centred). `None` if no sample of the
/// window has a full averaging window.
pub fn noise_rms(series: &[(Real, Real)], width: Real, t0: Real, t1: Real) -> Option<Real> {
    let smooth = moving_average(series, width);
    let mut k = 0;
    let (mut sum, mut n) = (0.0, 0usize);
    for &(t, y) in series.iter().filter(|&&(t, _)| t >= t0 && t <= t1) {
        while k < smooth.len() && smooth[k].0 < t {
            k += 1;
        }
        if let Some(&(ts, m)) = smooth.get(k) {
            if ts == t {
                sum += (y - m).powi(2);
                n += 1;
            }
        }
    }
    (n > 0).then(|| (sum / n as Real).sqrt())
}

/// First time at which `y` exceeds `threshold`, linearly interpolated between the last sample at
/// or below it and the first above it. `None` if it never does; the first sample's time if it
/// already does.
pub fn first_crossing(series: &[(Real, Real)], threshold: Real) -> Option<Real> {
    let k = series.iter().position(|&(_, y)| y > threshold)?;
    if k == 0 {
        return Some(series[0].0);
    }
    let ((t0, y0), (t1, y1)) = (series[k - 1], series[k]);
    Some(t0 + (t1 - t0) * (threshold - y0) / (y1 - y0))
}

/// The sample with the largest `y` in `[t0, t1]`, as `(t, y)`; the earliest on ties. `None` if no
/// finite sample lies in the window.
pub fn max_in(series: &[(Real, Real)], t0: Real, t1: Real) -> Option<(Real, Real)> {
    series
        .iter()
        .copied()
        .filter(|&(t, y)| t >= t0 && t <= t1 && y.is_finite())
        .fold(None, |best: Option<(Real, Real)>, p| match best {
            Some(b) if b.1 >= p.1 => Some(b),
            _ => Some(p),
        })
}

/// Largest and RMS absolute difference `|sim(t) − ref(t)|` over the reference points with
/// `t ≤ t_max`, the simulation linearly interpolated. `None` if the simulation does not cover
/// every such reference point (or there is none).
pub fn deviation(
    simulated: &[(Real, Real)],
    reference: &[(Real, Real)],
    t_max: Real,
) -> Option<(Real, Real)> {
    let diffs: Vec<Real> = reference
        .iter()
        .filter(|&&(t, _)| t <= t_max)
        .map(|&(t, y)| interpolate(simulated, t).map(|s| (s - y).abs()))
        .collect::<Option<_>>()?;
    if diffs.is_empty() {
        return None;
    }
    let max = diffs.iter().copied().fold(0.0, Real::max);
    let rms = (diffs.iter().map(|d| d * d).sum::<Real>() / diffs.len() as Real).sqrt();
    Some((max, rms))
}

/// A pointwise band `(t, lower, upper)` sorted by `t`.
pub type Band = [(Real, Real, Real)];

/// Fraction of the samples of `series` with `t` in `[t0, t1]` outside `excluded` that lie inside
/// the band (bounds linearly interpolated, inclusive). Samples where the band is not defined are
/// not counted. `None` if no sample counts.
pub fn fraction_inside(
    series: &[(Real, Real)],
    band: &Band,
    t0: Real,
    t1: Real,
    excluded: (Real, Real),
) -> Option<Real> {
    let lower: Vec<(Real, Real)> = band.iter().map(|&(t, lo, _)| (t, lo)).collect();
    let upper: Vec<(Real, Real)> = band.iter().map(|&(t, _, hi)| (t, hi)).collect();
    let (mut inside, mut counted) = (0usize, 0usize);
    for &(t, y) in series {
        if t < t0 || t > t1 || (t >= excluded.0 && t <= excluded.1) {
            continue;
        }
        let (Some(lo), Some(hi)) = (interpolate(&lower, t), interpolate(&upper, t)) else {
            continue;
        };
        counted += 1;
        if y >= lo && y <= hi {
            inside += 1;
        }
    }
    (counted > 0).then(|| inside as Real / counted as Real)
}

/// Arithmetic mean of the `y` of the samples with `t` in `[t0, t1]`; `None` if there is none.
/// For per-step data (diagnostics) where each step counts once.
pub fn sample_mean(series: &[(Real, Real)], t0: Real, t1: Real) -> Option<Real> {
    let w = window(series, t0, t1);
    (!w.is_empty()).then(|| w.iter().map(|p| p.1).sum::<Real>() / w.len() as Real)
}

/// Maps a series through `f(t, y) -> (t', y')` (e.g. to t*, p*).
pub fn map(series: &[(Real, Real)], f: impl Fn(Real, Real) -> (Real, Real)) -> Vec<(Real, Real)> {
    series.iter().map(|&(t, y)| f(t, y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Real, b: Real) -> bool {
        (a - b).abs() < 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn time_mean_of_a_ramp_and_partial_windows() {
        // y = 2t on [0, 4]: the mean over [1, 3] is 4; over [0.5, 1.5] it is 2 (end points
        // interpolated between samples 1 s apart).
        let ramp: Vec<_> = (0..=4).map(|i| (i as Real, 2.0 * i as Real)).collect();
        assert!(close(time_mean(&ramp, 1.0, 3.0).unwrap(), 4.0));
        assert!(close(time_mean(&ramp, 0.5, 1.5).unwrap(), 2.0));
        // A step: y = 0 until t = 1, then 1; the linear interpolant on [0, 2] has area 0.5 + 1.
        let step = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (2.0, 1.0)];
        assert!(close(time_mean(&step, 0.0, 2.0).unwrap(), 0.5));
        assert_eq!(time_mean(&ramp, 3.0, 5.0), None, "not covered");
        assert_eq!(time_mean(&ramp, 2.0, 2.0), None, "empty window");
    }

    #[test]
    fn moving_average_is_centred_and_drops_the_ends() {
        // Samples 0, 1, 0, 1, 0 at t = 0..4 with a window of 2 (three samples).
        let s: Vec<_> = [0.0, 1.0, 0.0, 1.0, 0.0]
            .iter()
            .enumerate()
            .map(|(i, &y)| (i as Real, y))
            .collect();
        let m = moving_average(&s, 2.0);
        assert_eq!(m.len(), 3, "t = 1, 2, 3 have full windows");
        assert!(close(m[0].1, 1.0 / 3.0) && m[0].0 == 1.0);
        assert!(close(m[1].1, 2.0 / 3.0));
        assert!(close(m[2].1, 1.0 / 3.0));
        assert!(moving_average(&[], 1.0).is_empty());
    }

    #[test]
    fn noise_of_an_alternating_signal() {
        // y = 5 ± 1 alternating, window 2 (three samples): the average at an up sample is
        // (4 + 6 + 4)/3 = 14/3 (deviation 4/3), at a down sample 16/3 (deviation −4/3): RMS 4/3.
        let s: Vec<_> = (0..=20)
            .map(|i| (i as Real, if i % 2 == 0 { 4.0 } else { 6.0 }))
            .collect();
        let n = noise_rms(&s, 2.0, 0.0, 20.0).unwrap();
        assert!(close(n, 4.0 / 3.0), "{n}");
        // A straight line has no noise.
        let line: Vec<_> = (0..=20).map(|i| (i as Real, 3.0 * i as Real)).collect();
        assert!(noise_rms(&line, 4.0, 0.0, 20.0).unwrap() < 1e-12);
        assert_eq!(noise_rms(&s, 2.0, 30.0, 40.0), None);
    }

    #[test]
    fn first_crossing_interpolates() {
        let s = [(0.0, 0.0), (1.0, 0.05), (2.0, 0.25), (3.0, 0.0)];
        // From 0.05 at t = 1 to 0.25 at t = 2: 0.1 is reached at 1.25.
        assert!(close(first_crossing(&s, 0.1).unwrap(), 1.25));
        assert_eq!(first_crossing(&s, 0.3), None);
        assert_eq!(first_crossing(&[(0.5, 1.0)], 0.1), Some(0.5));
    }

    #[test]
    fn max_in_window_and_earliest_on_ties() {
        let s = [
            (0.0, 9.0),
            (1.0, 2.0),
            (2.0, 3.0),
            (3.0, 3.0),
            (4.0, Real::NAN),
        ];
        assert_eq!(max_in(&s, 0.5, 4.0), Some((2.0, 3.0)));
        assert_eq!(max_in(&s, 0.0, 4.0), Some((0.0, 9.0)));
        assert_eq!(max_in(&s, 3.5, 4.0), None, "only a NaN there");
    }

    #[test]
    fn deviation_against_reference_points() {
        // Simulation y = t; reference points (1, 1.5), (2, 1.5), (4, 0): differences 0.5, 0.5
        // for t ≤ 3 (max 0.5, RMS 0.5); with t ≤ 4 the third needs the simulation up to 4.
        let sim = [(0.0, 0.0), (3.0, 3.0)];
        let reference = [(1.0, 1.5), (2.0, 1.5), (4.0, 0.0)];
        let (max, rms) = deviation(&sim, &reference, 3.0).unwrap();
        assert!(close(max, 0.5) && close(rms, 0.5));
        assert_eq!(deviation(&sim, &reference, 4.0), None);
        let (max, rms) = deviation(&sim, &[(1.0, 1.0), (2.0, 3.0)], 3.0).unwrap();
        assert!(close(max, 1.0) && close(rms, (0.5 as Real).sqrt()));
    }

    #[test]
    fn fraction_inside_a_band() {
        // Band [0, 1] on t ∈ [0, 10]; samples at t = 0..=10 with y = 0.5 except t = 3, 4 (y = 2)
        // and t = 8 (y = −1). Over [1, 9] excluding [3.5, 4.5]: t = 1, 2, 3, 5, 6, 7, 8, 9
        // counted (8), inside except t = 3 and 8: 6/8.
        let band = [(0.0, 0.0, 1.0), (10.0, 0.0, 1.0)];
        let s: Vec<_> = (0..=10)
            .map(|i| {
                let y = match i {
                    3 | 4 => 2.0,
                    8 => -1.0,
                    _ => 0.5,
                };
                (i as Real, y)
            })
            .collect();
        let f = fraction_inside(&s, &band, 1.0, 9.0, (3.5, 4.5)).unwrap();
        assert!(close(f, 0.75), "{f}");
        assert_eq!(fraction_inside(&s, &band, 11.0, 12.0, (0.0, 0.0)), None);
    }

    #[test]
    fn sample_mean_and_map() {
        let s = [(0.0, 1.0), (1.0, 2.0), (2.0, 6.0)];
        assert!(close(sample_mean(&s, 0.5, 2.0).unwrap(), 4.0));
        assert_eq!(sample_mean(&s, 3.0, 4.0), None);
        assert_eq!(map(&s, |t, y| (2.0 * t, -y))[2], (4.0, -6.0));
    }
}
