//! Hold windows found from the joint states alone.
//!
//! A contact, seen in the finger joints (the BH8's three; any hand's
//! positions on its own topic but the wrist), is a *grasp*: the fingers
//! close (each rises from open to where it stops), stay closed while the
//! hand holds, and open again. The hold window is the still-closed part:
//! from the moment the last finger stops closing to the moment the fingers
//! start opening.
//!
//! For each grasp — a run of samples in which some finger is closed further
//! than [`JointSegmentOptions::closed_above_rad`] — and for each finger that
//! takes part (its plateau is above that level):
//!
//! - its plateau level L is the median of its samples in the upper half of
//!   its range in the grasp, taken again over the samples above 90 % of that
//!   first median, so the ramps do not pull it down;
//! - the plateau's lower edge H is the lower of 90 % of L and L − 4σ, σ the
//!   plateau's robust spread (1.4826 × its median absolute deviation): a
//!   finger pressing on an object creeps under its force controller, and
//!   that noise must not be taken for motion;
//! - its closing ramp, the samples between 20 % of L and H before it first
//!   reaches H, is fitted with a straight line in time, and where that line
//!   reaches L is when the finger stopped; its opening ramp, the samples in
//!   the same band after it last leaves H, gives likewise when it started to
//!   open. Fits in time make the result independent of the sampling rate and
//!   of jitter in the stamps. A ramp too short to fit (fewer than two samples
//!   in the band) puts the stop where the finger first reaches H and the
//!   opening where it last leaves it.
//!
//! The window then starts at the first sample [`JointSegmentOptions::settle_s`]
//! or more after the last finger stops, and ends at the sample nearest the
//! moment the fingers start to open (the median of the fingers' estimates:
//! one command opens them all). A grasp
//! shorter than [`JointSegmentOptions::min_grasp_s`] is ignored (a twitch, not
//! a contact).

use feel_log::Matrix;

/// Parameters of `--segment joints`, with their defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSegmentOptions {
    /// A finger closed further than this (rad) means the hand is grasping. 0.2.
    pub closed_above_rad: f64,
    /// Time after the last finger stops before the hold starts, s. 0.
    pub settle_s: f64,
    /// Shortest grasp that counts as a contact, s. 0.2.
    pub min_grasp_s: f64,
}

impl Default for JointSegmentOptions {
    fn default() -> Self {
        JointSegmentOptions { closed_above_rad: 0.2, settle_s: 0.0, min_grasp_s: 0.2 }
    }
}

impl JointSegmentOptions {
    /// As `name=value` pairs for the session metadata.
    pub fn describe(&self) -> Vec<(&'static str, String)> {
        vec![
            ("closed_above_rad", format!("{}", self.closed_above_rad)),
            ("settle_s", format!("{}", self.settle_s)),
            ("min_grasp_s", format!("{}", self.min_grasp_s)),
        ]
    }
}

/// A hold window: the samples `first..=last` of the finger series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HoldWindow {
    /// First sample in the hold.
    pub first: usize,
    /// Last sample in the hold.
    pub last: usize,
}

/// A grasp that gave no window, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    /// Stamp of the grasp's first sample, ns.
    pub start_nanos: u64,
    /// Why.
    pub reason: String,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

/// Least-squares line through `(t, p)`; `None` with fewer than two points or
/// no spread in time.
fn fit_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let mean_t = points.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_p = points.iter().map(|p| p.1).sum::<f64>() / n;
    let stt: f64 = points.iter().map(|p| (p.0 - mean_t).powi(2)).sum();
    if stt <= 0.0 {
        return None;
    }
    let stp: f64 = points.iter().map(|p| (p.0 - mean_t) * (p.1 - mean_p)).sum();
    let slope = stp / stt;
    Some((mean_p - slope * mean_t, slope))
}

/// When one finger stopped closing and started opening within a grasp, s
/// (relative to the grasp's first stamp), or `None` if it does not take part.
fn finger_plateau(times: &[f64], positions: &[f64], closed_above_rad: f64) -> Option<(f64, f64)> {
    let max = positions.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut upper: Vec<f64> = positions.iter().copied().filter(|&p| p >= 0.5 * max).collect();
    if upper.is_empty() {
        return None;
    }
    let rough = median(&mut upper);
    // Again without the ramps' samples, which would pull the level down.
    let mut plateau: Vec<f64> = upper.into_iter().filter(|&p| p >= 0.9 * rough).collect();
    let level = median(&mut plateau);
    if level <= closed_above_rad {
        return None;
    }
    // The plateau's noise (a finger pressing on an object creeps under its
    // force controller): the ramp starts only well outside it.
    let mut deviations: Vec<f64> = plateau.iter().map(|p| (p - level).abs()).collect();
    let sigma = 1.4826 * median(&mut deviations);
    let high = (0.9 * level).min(level - 4.0 * sigma);
    let low = 0.2 * level;
    let reached = positions.iter().position(|&p| p >= high)?;
    let left = positions.iter().rposition(|&p| p >= high)?;
    let band = |range: std::ops::Range<usize>| -> Vec<(f64, f64)> {
        range
            .filter(|&i| positions[i] >= low && positions[i] < high)
            .map(|i| (times[i], positions[i]))
            .collect()
    };
    let crossing = |line: Option<(f64, f64)>, sign: f64, fallback: f64| match line {
        Some((a, b)) if b * sign > 0.0 => (level - a) / b,
        _ => fallback,
    };
    let stop = crossing(fit_line(&band(0..reached)), 1.0, times[reached]);
    let open = crossing(fit_line(&band(left + 1..positions.len())), -1.0, times[left]);
    Some((stop.clamp(times[0], times[left]), open.clamp(times[reached], times[times.len() - 1])))
}

/// The hold windows in a series of finger samples (`stamps_nanos[i]`, row
/// `i` of `fingers` = the finger joints, rad, closing towards larger
/// values), in order, and the grasps that gave none.
pub fn hold_windows(
    stamps_nanos: &[u64],
    fingers: &Matrix,
    options: &JointSegmentOptions,
) -> (Vec<HoldWindow>, Vec<Rejected>) {
    let mut windows = Vec::new();
    let mut rejected = Vec::new();
    let samples = fingers.samples().min(stamps_nanos.len());
    let closed = |i: usize| fingers.row(i).iter().any(|&p| p > options.closed_above_rad);
    let mut i = 0;
    while i < samples {
        if !closed(i) {
            i += 1;
            continue;
        }
        let start = i;
        while i < samples && closed(i) {
            i += 1;
        }
        // The grasp, with one open sample either side where there is one, so
        // the ramps are seen whole.
        let (a, b) = (start.saturating_sub(1), i.min(samples - 1));
        let t0 = stamps_nanos[a];
        let seconds = |s: u64| (s - t0) as f64 / 1e9;
        let duration = seconds(stamps_nanos[i - 1]) - seconds(stamps_nanos[start]);
        if duration < options.min_grasp_s {
            continue;
        }
        if i == samples {
            rejected.push(Rejected {
                start_nanos: stamps_nanos[start],
                reason: "the fingers are still closed where the data end".into(),
            });
            continue;
        }
        if start == 0 {
            rejected.push(Rejected {
                start_nanos: stamps_nanos[start],
                reason: "the fingers are already closed where the data begin".into(),
            });
            continue;
        }
        let times: Vec<f64> = stamps_nanos[a..=b].iter().map(|&s| seconds(s)).collect();
        let mut stops = Vec::new();
        let mut opens = Vec::new();
        for f in 0..fingers.channels() {
            let positions: Vec<f64> = (a..=b).map(|s| fingers.row(s)[f]).collect();
            if let Some((stop, open)) = finger_plateau(&times, &positions, options.closed_above_rad) {
                stops.push(stop);
                opens.push(open);
            }
        }
        let hold_start = stops.iter().copied().fold(f64::NEG_INFINITY, f64::max) + options.settle_s;
        // One command opens every finger: the median of their estimates is
        // the moment, without the early bias the earliest one would have.
        let hold_end = if opens.is_empty() { f64::NEG_INFINITY } else { median(&mut opens) };
        // From the first sample at or after the last stop to the sample
        // nearest the first opening (the last one still at the plateau).
        let mut periods: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let half_period = 0.5 * median(&mut periods);
        let first = times.iter().position(|&t| t >= hold_start - 1e-9);
        let last = times.iter().rposition(|&t| t < hold_end + half_period);
        match (first, last) {
            (Some(f), Some(l)) if l >= f && !stops.is_empty() => {
                windows.push(HoldWindow { first: a + f, last: a + l });
            }
            _ => rejected.push(Rejected {
                start_nanos: stamps_nanos[start],
                reason: format!(
                    "no still-closed phase: the fingers start to open ({:.3} s into the grasp) before the last one stops closing ({:.3} s)",
                    hold_end, hold_start
                ),
            }),
        }
    }
    (windows, rejected)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grasp at `rate` Hz: `open` samples open, fingers closing at 1.6 rad/s
    /// to `stops`, `hold` samples held with a wobble of `wobble` rad, opening
    /// at 3 rad/s, then open again.
    fn grasp(
        rate: f64,
        stops: [f64; 3],
        hold: usize,
        wobble: f64,
    ) -> (Vec<u64>, Vec<[f64; 3]>, usize, usize) {
        let dt = 1.0 / rate;
        let mut fingers: Vec<[f64; 3]> = Vec::new();
        for _ in 0..10 {
            fingers.push([0.0; 3]);
        }
        let furthest = stops.iter().copied().fold(0.0, f64::max);
        let ticks = (furthest / (1.6 * dt)).ceil() as usize;
        for k in 1..=ticks {
            fingers.push(stops.map(|s| (1.6 * dt * k as f64).min(s)));
        }
        let hold_first = fingers.len();
        for j in 0..hold {
            let w = if j % 2 == 0 { wobble } else { -wobble };
            fingers.push(stops.map(|s| s + w));
        }
        let hold_last = fingers.len() - 1;
        let open_ticks = (furthest / (3.0 * dt)).ceil() as usize;
        for k in 1..=open_ticks {
            fingers.push(stops.map(|s| s * (1.0 - k as f64 / open_ticks as f64)));
        }
        for _ in 0..10 {
            fingers.push([0.0; 3]);
        }
        let stamps = (0..fingers.len()).map(|i| (i as f64 * dt * 1e9).round() as u64).collect();
        (stamps, fingers, hold_first, hold_last)
    }

    #[test]
    fn the_hold_is_found_at_any_rate() {
        for rate in [50.0, 100.0, 333.0] {
            for wobble in [0.0, 0.03] {
                let hold = (rate as usize).max(50);
                let (stamps, fingers, first, last) = grasp(rate, [1.0, 1.2, 0.9], hold, wobble);
                let (windows, rejected) =
                    hold_windows(&stamps, &Matrix::from_rows(&fingers), &JointSegmentOptions::default());
                assert!(rejected.is_empty(), "{rejected:?}");
                assert_eq!(windows.len(), 1, "{rate} Hz");
                let w = windows[0];
                // The last finger's stop sample counts as held, and a wobble
                // in the hold blurs the stop by wobble / closing speed.
                let early = 1 + (wobble / (1.6 / rate)).ceil() as usize;
                assert!(w.first + early >= first && w.first <= first, "{rate} Hz: {w:?} vs {first}..={last}");
                assert_eq!(w.last, last, "{rate} Hz, wobble {wobble}");
            }
        }
    }

    #[test]
    fn a_finger_that_never_closes_does_not_stop_the_others() {
        let (stamps, mut fingers, first, last) = grasp(50.0, [1.0, 1.1, 0.9], 50, 0.0);
        for f in &mut fingers {
            f[2] = 0.01;
        }
        let (windows, _) =
            hold_windows(&stamps, &Matrix::from_rows(&fingers), &JointSegmentOptions::default());
        assert_eq!(windows.len(), 1);
        assert!(windows[0].first <= first && windows[0].first + 1 >= first);
        assert_eq!(windows[0].last, last);
    }

    #[test]
    fn grasps_cut_off_by_the_data_and_twitches_are_not_windows() {
        let (stamps, fingers, _, _) = grasp(50.0, [1.0, 1.0, 1.0], 50, 0.0);
        let options = JointSegmentOptions::default();
        let (windows, rejected) = hold_windows(&stamps[..40], &Matrix::from_rows(&fingers[..40]), &options);
        assert!(windows.is_empty());
        assert!(rejected[0].reason.contains("still closed where the data end"), "{rejected:?}");
        let (windows, rejected) = hold_windows(&stamps[30..], &Matrix::from_rows(&fingers[30..]), &options);
        assert!(windows.is_empty());
        assert!(rejected[0].reason.contains("already closed"), "{rejected:?}");
        // A 0.1 s twitch.
        let mut twitch = vec![[0.0; 3]; 30];
        for s in &mut twitch[10..15] {
            *s = [0.5; 3];
        }
        let stamps: Vec<u64> = (0..30).map(|i| i * 20_000_000).collect();
        assert_eq!(hold_windows(&stamps, &Matrix::from_rows(&twitch), &options), (vec![], vec![]));
    }
}
