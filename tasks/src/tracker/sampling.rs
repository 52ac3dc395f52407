//! Adaptive start sampling (BeyondMimic's `adaptive_sampling`): where
//! episodes start is drawn by where recent episodes failed, so the hard
//! parts of the library are practised more.
//!
//! The start span of clip `c`, `[0, max(0, duration_c − start_margin_s)]`,
//! is cut into `B_c = max(1, ⌈span / bin_s⌉)` bins; all clips' bins are
//! one list `b = 0..B`. After each finished episode of this env:
//!
//! ```text
//! fail[b] ← (1 − ema) · fail[b] + ema · [the episode terminated in bin b]
//! ```
//!
//! (`fail[b]` is the recent fraction of episodes that failed in `b`).
//! Episodes then start in bin `b` with probability
//!
//! ```text
//! p[b] ∝ Σ_{k < kernel_bins, b+k in the same clip} λᵏ · (fail[b+k] + uniform_ratio / B)
//! ```
//!
//! and at a time uniform within the bin. With no failures yet this is
//! uniform over time (clips weighted by their length). Each env keeps its
//! own statistics (envs step in parallel; one shared table would make the
//! episodes depend on thread timing).

use super::config::TrackerConfigError;
use rand::Rng;
use serde::{Deserialize, Serialize};
use striker_sim::motion::MotionLibrary;

/// Adaptive sampling of episode starts (BeyondMimic's defaults where it
/// has them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdaptiveSamplingConfig {
    /// Default true. Off: the clip uniformly, then the start time
    /// uniformly in its start span.
    pub enabled: bool,
    /// Bin width, s. Default 1.0.
    pub bin_s: f64,
    /// Probability mass spread uniformly over the bins, relative to a
    /// failure rate of 1 (`adaptive_uniform_ratio`). Default 0.1.
    pub uniform_ratio: f64,
    /// Weight of the newest episode in the failure averages, per finished
    /// episode of this env. Default 0.02 (BeyondMimic's 0.001 is per step
    /// over thousands of envs' failures; an env here ends an episode every
    /// few hundred steps).
    pub ema: f64,
    /// Bins a failure also draws starts to, itself and those before it:
    /// `adaptive_kernel_size`. Default 1.
    pub kernel_bins: usize,
    /// Decay λ of the kernel per bin. Default 0.8.
    pub kernel_lambda: f64,
}

impl Default for AdaptiveSamplingConfig {
    fn default() -> Self {
        AdaptiveSamplingConfig {
            enabled: true,
            bin_s: 1.0,
            uniform_ratio: 0.1,
            ema: 0.02,
            kernel_bins: 1,
            kernel_lambda: 0.8,
        }
    }
}

impl AdaptiveSamplingConfig {
    pub(crate) fn validate(&self) -> Result<(), TrackerConfigError> {
        let err = |key, value: &dyn std::fmt::Display, reason| {
            Err(TrackerConfigError {
                key,
                value: value.to_string(),
                reason,
            })
        };
        if !(self.bin_s > 0.0 && self.bin_s.is_finite()) {
            return err(
                "tracker.adaptive_sampling.bin_s",
                &self.bin_s,
                "must be > 0",
            );
        }
        if !(self.uniform_ratio > 0.0 && self.uniform_ratio.is_finite()) {
            return err(
                "tracker.adaptive_sampling.uniform_ratio",
                &self.uniform_ratio,
                "must be > 0 (every start stays possible)",
            );
        }
        if !(self.ema > 0.0 && self.ema <= 1.0) {
            return err(
                "tracker.adaptive_sampling.ema",
                &self.ema,
                "must be in (0, 1]",
            );
        }
        if self.kernel_bins == 0 {
            return err("tracker.adaptive_sampling.kernel_bins", &0, "must be >= 1");
        }
        if !(0.0..=1.0).contains(&self.kernel_lambda) {
            return err(
                "tracker.adaptive_sampling.kernel_lambda",
                &self.kernel_lambda,
                "must be in [0, 1]",
            );
        }
        Ok(())
    }
}

/// One start bin of [`super::TrackerEnv::start_distribution`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StartBin {
    /// Library index of the clip.
    pub clip: usize,
    /// The bin's start and end, s into the clip.
    pub start_s: f64,
    pub end_s: f64,
    /// The probability that the next episode starts in it.
    pub probability: f64,
}

/// One env's failure statistics and start sampler.
#[derive(Clone, Debug)]
pub(crate) struct StartSampler {
    config: AdaptiveSamplingConfig,
    /// Per bin: clip, start of the bin, end of the bin (s into the clip).
    bins: Vec<(usize, f64, f64)>,
    /// Per clip: its first bin.
    first_bin: Vec<usize>,
    fail: Vec<f64>,
    prob: Vec<f64>,
}

impl StartSampler {
    pub fn new(
        library: &MotionLibrary,
        start_margin_s: f64,
        config: AdaptiveSamplingConfig,
    ) -> Self {
        let (mut bins, mut first_bin) = (Vec::new(), Vec::new());
        for (c, clip) in library.clips.iter().enumerate() {
            first_bin.push(bins.len());
            let span = (clip.duration() - start_margin_s).max(0.0);
            let n = ((span / config.bin_s).ceil() as usize).max(1);
            for j in 0..n {
                let lo = j as f64 * config.bin_s;
                bins.push((c, lo.min(span), ((j + 1) as f64 * config.bin_s).min(span)));
            }
        }
        let n = bins.len();
        StartSampler {
            config,
            bins,
            first_bin,
            fail: vec![0.0; n],
            prob: vec![0.0; n],
        }
    }

    fn bin_of(&self, clip: usize, t: f64) -> usize {
        let first = self.first_bin[clip];
        let end = self
            .first_bin
            .get(clip + 1)
            .copied()
            .unwrap_or(self.bins.len());
        let j = (t.max(0.0) / self.config.bin_s) as usize;
        (first + j).min(end - 1)
    }

    /// Folds in a finished episode on `clip` that ended `t` s into it.
    pub fn record(&mut self, clip: usize, t: f64, failed: bool) {
        let keep = 1.0 - self.config.ema;
        for f in &mut self.fail {
            *f *= keep;
        }
        if failed {
            let b = self.bin_of(clip, t);
            self.fail[b] += self.config.ema;
        }
    }

    /// The start probability of every bin (sums to 1), in bin order.
    pub fn probabilities(&mut self) -> &[f64] {
        let c = &self.config;
        let u = c.uniform_ratio / self.bins.len() as f64;
        let mut total = 0.0;
        for b in 0..self.bins.len() {
            let clip = self.bins[b].0;
            let mut p = 0.0;
            let mut w = 1.0;
            for k in 0..c.kernel_bins {
                match self.bins.get(b + k) {
                    Some(&(other, ..)) if other == clip => p += w * (self.fail[b + k] + u),
                    _ => break,
                }
                w *= c.kernel_lambda;
            }
            self.prob[b] = p;
            total += p;
        }
        for p in &mut self.prob {
            *p /= total;
        }
        &self.prob
    }

    /// Draws a clip and a start time.
    pub fn sample<R: Rng + ?Sized>(&mut self, rng: &mut R) -> (usize, f64) {
        let x: f64 = rng.random();
        let probs = self.probabilities();
        let mut acc = 0.0;
        let mut pick = probs.len() - 1;
        for (b, p) in probs.iter().enumerate() {
            acc += p;
            if x < acc {
                pick = b;
                break;
            }
        }
        let (clip, lo, hi) = self.bins[pick];
        let t = if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        };
        (clip, t)
    }

    /// Per bin: clip index and the bin's start and end, s.
    pub fn bins(&self) -> &[(usize, f64, f64)] {
        &self.bins
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn sampler(config: AdaptiveSamplingConfig) -> (StartSampler, MotionLibrary) {
        // 10 s chains of the built-in clips, and the clips themselves.
        let builtin = MotionLibrary::builtin(&striker_sim::robot::g1());
        let mut lib = builtin.chained(10.0).unwrap();
        lib.clips.extend(builtin.clips);
        (StartSampler::new(&lib, 1.0, config), lib)
    }

    #[test]
    fn bins_cover_each_clips_start_span_and_start_uniform() {
        let (mut s, lib) = sampler(AdaptiveSamplingConfig::default());
        for (c, clip) in lib.clips.iter().enumerate() {
            let span = (clip.duration() - 1.0).max(0.0);
            let mine: Vec<_> = s.bins().iter().filter(|b| b.0 == c).collect();
            assert_eq!(
                mine.len(),
                ((span / 1.0).ceil() as usize).max(1),
                "{}",
                clip.name
            );
            assert_eq!(
                mine.last().unwrap().2,
                span,
                "{}: the last bin ends at the span",
                clip.name
            );
        }
        let n = s.bins().len() as f64;
        let p = s.probabilities();
        assert!(
            p.iter().all(|&x| (x - 1.0 / n).abs() < 1e-12),
            "no failures: uniform over bins"
        );
    }

    #[test]
    fn failures_raise_their_bin_and_the_kernel_reaches_back_within_the_clip_only() {
        let config = AdaptiveSamplingConfig {
            kernel_bins: 3,
            kernel_lambda: 0.5,
            ..AdaptiveSamplingConfig::default()
        };
        let (mut s, _) = sampler(config);
        // A clip with at least two bins; fail in its second bin.
        let clip = (0..s.first_bin.len())
            .find(|&c| s.bin_of(c, 1e9) > s.first_bin[c])
            .expect("a clip with two bins");
        let first = s.first_bin[clip];
        for _ in 0..50 {
            s.record(clip, 1.5, true);
        }
        let n = s.bins().len() as f64;
        let fail = 1.0 - 0.98f64.powi(50);
        assert!((s.fail[first + 1] - fail).abs() < 1e-12);
        let u = 0.1 / n;
        let p = s.probabilities().to_vec();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Unnormalised weight of bin b: Σ_k 0.5ᵏ (fail[b+k] + u) while b+k is in b's clip.
        let w = |b: usize| {
            (0..3)
                .take_while(|k| s.bins().get(b + k).is_some_and(|x| x.0 == s.bins()[b].0))
                .map(|k| 0.5f64.powi(k as i32) * (if b + k == first + 1 { fail } else { 0.0 } + u))
                .sum::<f64>()
        };
        assert!(
            w(first) > w(first + 2),
            "the bin before the failure is drawn to it"
        );
        for b in [first, first + 1] {
            assert!(
                (p[b] / p[first + 1] - w(b) / w(first + 1)).abs() < 1e-9,
                "bin {b}"
            );
        }
        if first > 0 {
            // The previous clip's last bin: only itself, the failure is another clip's.
            assert!((p[first - 1] / p[first + 1] - u / w(first + 1)).abs() < 1e-9);
        }
        // Draws follow: the failing bin is picked far more often than 1/n.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let hits = (0..2000)
            .filter(|_| {
                let (c, t) = s.sample(&mut rng);
                c == clip && (1.0..2.0).contains(&t)
            })
            .count();
        let want = p[first + 1] * 2000.0;
        assert!(
            (hits as f64 - want).abs() < 4.0 * want.sqrt() + 5.0,
            "{hits} vs {want}"
        );
        assert!(p[first + 1] > 5.0 / n);
    }

    #[test]
    fn successes_decay_the_failure_averages() {
        let (mut s, _) = sampler(AdaptiveSamplingConfig::default());
        s.record(0, 0.2, true);
        let f = s.fail[0];
        s.record(0, 0.2, false);
        assert!((s.fail[0] - f * 0.98).abs() < 1e-15);
    }
}
