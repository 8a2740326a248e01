//! Finite time, shown rather than claimed (DESIGN §5): the error envelope
//! E(t) = max_{τ ≥ t} ‖e(τ)‖ and the time it spends in each decade.
//! Finite-time convergence: the time per decade falls from decade to decade
//! (homogeneity of negative degree); exponential convergence: it stays
//! roughly constant (ln 10 / decay rate).
//!
//! The envelope falls below a level exactly when ‖e‖ stays below it from
//! then on, i.e. at the convergence time T(level) of `sim::metrics`, so the
//! decades are computed online by [`DecadeClocks`] (one clock per level).

use crate::sim::metrics::ConvergenceClock;

/// E(t_k) = max_{j ≥ k} ‖e(t_j)‖ of a series already in memory (the
/// finite-time plot's decimated trace: its columns keep their maxima, so the
/// envelope is exact there).
pub fn envelope(norms: &[f64]) -> Vec<f64> {
    let mut env = norms.to_vec();
    for k in (0..env.len().saturating_sub(1)).rev() {
        env[k] = env[k].max(env[k + 1]);
    }
    env
}

/// One decade [10^(k−1), 10^k) of the envelope and the time spent in it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Decade {
    /// Upper level of the decade (m).
    pub from: f64,
    /// Lower level (m).
    pub to: f64,
    /// Time the envelope takes to fall from `from` to `to` (s).
    pub duration: f64,
}

/// Levels below `top` watched for decades: down to 10⁻¹⁸ × `top`, far under
/// any floor a double-precision run reaches.
const DECADE_LEVELS: usize = 19;

/// The envelope's crossing times of the levels `top`, `top`/10, …, kept online.
#[derive(Debug, Clone)]
pub struct DecadeClocks {
    clocks: Vec<ConvergenceClock>,
    /// The last instant seen (s).
    t_end: f64,
}

impl DecadeClocks {
    /// Clocks for the levels `top`, `top`/10, … (m), nothing seen yet.
    pub fn new(top: f64) -> DecadeClocks {
        let mut clocks = Vec::with_capacity(DECADE_LEVELS);
        let mut level = top;
        for _ in 0..DECADE_LEVELS {
            clocks.push(ConvergenceClock::new(level));
            level /= 10.0;
        }
        DecadeClocks { clocks, t_end: 0.0 }
    }

    /// ‖e(t)‖ (m) at the next instant.
    pub fn push(&mut self, t: f64, norm: f64) {
        for c in &mut self.clocks {
            c.push(t, norm);
        }
        self.t_end = t;
    }

    /// The decades crossed completely, from `top` downwards, stopping at the
    /// first level never reached (the floor). A level counts once the error
    /// has stayed below it for the hold of [`ConvergenceClock::settled_by`]
    /// (the last 10 % of the run): a dip in the last periods is not a floor.
    pub fn decades(&self) -> Vec<Decade> {
        self.decades_by(|c| c.settled_by(self.t_end))
    }

    /// The decades the envelope crossed by the last instant, held there or
    /// not: each level at its crossing time ([`ConvergenceClock::since`]),
    /// the time E(t) falls below it. A failed run's decades: it claims no
    /// floor for a hold to protect, its metrics describe the run, and its
    /// status names that crossing ("below 1e-3 m only since t = 0.978 s"),
    /// where [`DecadeClocks::decades`] left out the decade it ended.
    pub fn crossed(&self) -> Vec<Decade> {
        self.decades_by(ConvergenceClock::since)
    }

    /// The decades whose both levels have a time by `at`, from `top` down to
    /// the first level without one.
    fn decades_by(&self, at: impl Fn(&ConvergenceClock) -> Option<f64>) -> Vec<Decade> {
        let mut out = Vec::new();
        for w in self.clocks.windows(2) {
            match (at(&w[0]), at(&w[1])) {
                (Some(a), Some(b)) => out.push(Decade {
                    from: w[0].level,
                    to: w[1].level,
                    duration: b - a,
                }),
                _ => break,
            }
        }
        out
    }
}

/// The decades the envelope crosses completely, from `top` (m) downwards,
/// stopping at the first level it never reaches (the floor).
pub fn decade_times(t: &[f64], norms: &[f64], top: f64) -> Vec<Decade> {
    let mut c = DecadeClocks::new(top);
    for (&t, &e) in t.iter().zip(norms) {
        c.push(t, e);
    }
    c.decades()
}

#[cfg(test)]
mod tests {
    use super::*;

    // The whole-series definition the online clocks are checked against.
    /// E(t_k) = max_{j ≥ k} ‖e(t_j)‖.
    pub fn envelope(norms: &[f64]) -> Vec<f64> {
        let mut env = norms.to_vec();
        for k in (0..env.len().saturating_sub(1)).rev() {
            env[k] = env[k].max(env[k + 1]);
        }
        env
    }

    /// Time (s) at which the envelope first drops below `level`.
    pub fn crossing(t: &[f64], env: &[f64], level: f64) -> Option<f64> {
        env.iter().position(|&e| e < level).map(|k| t[k])
    }

    /// A decade ended in the last 10 % of the series: `crossed` has it, at
    /// the envelope's crossings; `decades` does not (its lower level is not
    /// held). Above that they agree.
    #[test]
    fn crossed_keeps_a_decade_ended_in_the_last_tenth() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
        // 1e-2 at 0.475 s and 1e-3 at 0.95 s, plus a bump at 0.5 s (3×,
        // above 1e-2) that the envelope carries back: E crosses 1e-2 after it.
        let e: Vec<f64> = t
            .iter()
            .map(|&t| 0.1 * 10f64.powf(-2.0 * t / 0.95) * if (t - 0.5).abs() < 1e-9 { 3.0 } else { 1.0 })
            .collect();
        let mut c = DecadeClocks::new(1e-2);
        for (&t, &e) in t.iter().zip(&e) {
            c.push(t, e);
        }
        let env = envelope(&e);
        let (a, b) = (
            crossing(&t, &env, 1e-2).unwrap(),
            crossing(&t, &env, 1e-3).unwrap(),
        );
        assert!(
            a > 0.5 && b > 0.9,
            "the bump delays 1e-2, 1e-3 is in the last tenth: {a} {b}"
        );
        let crossed = c.crossed();
        assert_eq!(crossed.len(), 1, "{crossed:?}");
        assert_eq!((crossed[0].from, crossed[0].to), (1e-2, 1e-3));
        assert!(
            (crossed[0].duration - (b - a)).abs() < 1e-12,
            "{crossed:?} {a} {b}"
        );
        assert!(c.decades().is_empty(), "{:?}", c.decades());
    }

    /// Exponential decay e^{−λt}: every decade takes ln(10)/λ.
    #[test]
    fn exponential_decay_spends_equal_time_per_decade() {
        let t: Vec<f64> = (0..20_000).map(|k| k as f64 * 1e-3).collect();
        let e: Vec<f64> = t.iter().map(|t| (-4.0 * t).exp()).collect();
        let d = decade_times(&t, &e, 0.1);
        assert!(d.len() >= 5);
        for x in &d {
            assert!((x.duration - 10f64.ln() / 4.0).abs() < 2e-3, "{x:?}");
        }
    }

    /// A finite-time profile (T − t)^2 spends ever shorter times per decade.
    #[test]
    fn finite_time_profile_spends_shrinking_time_per_decade() {
        let t: Vec<f64> = (0..20_000).map(|k| k as f64 * 1e-4).collect();
        let e: Vec<f64> = t.iter().map(|t| (1.5 - t).max(0.0).powi(2)).collect();
        // Decades are spaced by (T − t) ∝ 10^(−k/2): each takes 1/√10 of the one
        // before; compare those resolved by at least 20 samples.
        let d: Vec<Decade> = decade_times(&t, &e, 0.1)
            .into_iter()
            .filter(|d| d.duration > 2e-3)
            .collect();
        assert!(d.len() >= 3);
        for w in d.windows(2) {
            assert!(
                (w[1].duration / w[0].duration - 10f64.sqrt().recip()).abs() < 0.05,
                "{d:?}"
            );
        }
    }

    /// The online clocks cross where the envelope, computed from the whole
    /// series, first drops below each level — a crossing that leaves less
    /// than `MIN_HOLD` of the series after it does not count (T(ε)'s rule).
    #[test]
    fn clocks_cross_where_the_envelope_does() {
        use crate::sim::metrics::MIN_HOLD;
        let t: Vec<f64> = (0..5000).map(|k| k as f64 * 1e-3).collect();
        // Decaying with a ripple, so ‖e‖ re-crosses each level several times.
        let e: Vec<f64> = t
            .iter()
            .map(|t| 0.05 * (-3.0 * t).exp() * (1.0 + 0.9 * (40.0 * t).sin()))
            .collect();
        let env = envelope(&e);
        let t_end = t[t.len() - 1];
        let held = |level: f64| crossing(&t, &env, level).filter(|&c| t_end - c >= MIN_HOLD * t_end);
        let d = decade_times(&t, &e, 1e-2);
        assert!(d.len() >= 3, "{d:?}");
        let mut level = 1e-2;
        let mut prev = held(level).unwrap();
        for x in &d {
            let next = held(level / 10.0).unwrap();
            assert_eq!((x.from, x.duration), (level, next - prev));
            (level, prev) = (level / 10.0, next);
        }
        assert_eq!(held(level / 10.0), None, "stops at the floor");
        // Here the next level's envelope crossing exists, late in the series:
        // the hold rule, not the level, ends the decades.
        assert!(crossing(&t, &env, level / 10.0).is_some_and(|c| c > 0.9 * t_end));
    }

    #[test]
    fn envelope_is_the_running_max_from_the_right() {
        assert_eq!(envelope(&[3.0, 1.0, 2.0, 0.5]), vec![3.0, 2.0, 2.0, 0.5]);
    }
}
