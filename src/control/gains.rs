//! Gains and exponents of the nominal finite-time chain (DESIGN §4, \[R\]):
//! e⃛ = w = −k1 sig(e)^a1 − k2 sig(ė)^a2 − k3 sig(ë)^a3, with
//! a3 = α, a2 = α/(2 − α), a1 = a2 a3/(2 a3 − a2) (Bhat & Bernstein 2005,
//! Prop. 8.1), and s³ + k3 s² + k2 s + k1 Hurwitz.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The exponents (a1, a2, a3) of the chain for a given α ∈ (0, 1].
pub fn exponents(alpha: f64) -> (f64, f64, f64) {
    let a3 = alpha;
    let a2 = alpha / (2.0 - alpha);
    let a1 = a2 * a3 / (2.0 * a3 - a2);
    (a1, a2, a3)
}

/// Routh–Hurwitz for s³ + k3 s² + k2 s + k1: all coefficients > 0 and k3 k2 > k1.
pub fn is_hurwitz(k1: f64, k2: f64, k3: f64) -> bool {
    k1 > 0.0 && k2 > 0.0 && k3 > 0.0 && k3 * k2 > k1
}

/// Gains of the nominal chain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FiniteTimeGains {
    /// Gain k1 on sig(e)^a1 (1/s³ at α = 1).
    pub k1: f64,
    /// Gain k2 on sig(ė)^a2 (1/s² at α = 1).
    pub k2: f64,
    /// Gain k3 on sig(ë)^a3 (1/s at α = 1).
    pub k3: f64,
    /// α ∈ (0, 1]; 1 = the exponential (asymptotic) baseline.
    pub alpha: f64,
}

impl FiniteTimeGains {
    /// Triple pole at −p: k3 = 3p, k2 = 3p², k1 = p³.
    pub fn triple_pole(p: f64, alpha: f64) -> Self {
        FiniteTimeGains {
            k1: p * p * p,
            k2: 3.0 * p * p,
            k3: 3.0 * p,
            alpha,
        }
    }

    /// The exponents (a1, a2, a3) of this α (see [`exponents`]).
    pub fn exponents(&self) -> (f64, f64, f64) {
        exponents(self.alpha)
    }

    /// w(e, ė, ë) for one coordinate.
    pub fn w(&self, e: f64, ed: f64, edd: f64) -> f64 {
        let (a1, a2, a3) = self.exponents();
        let sig = super::sig_scalar;
        -self.k1 * sig(e, a1) - self.k2 * sig(ed, a2) - self.k3 * sig(edd, a3)
    }

    /// Refuse gains that cannot work: non-finite, not Hurwitz, α outside (0, 1].
    pub fn validate(&self) -> Result<()> {
        let FiniteTimeGains { k1, k2, k3, alpha } = *self;
        if !alpha.is_finite() {
            return Err(Error::new(
                "controller.alpha",
                format!("α = {alpha} is not a finite number"),
                "use α in (0, 1): 0.9 is the default for finite time; α = 1 is the exponential baseline",
            ));
        }
        if ![k1, k2, k3].iter().all(|v| v.is_finite()) {
            // From `poles` (k1 = p³ overflows for p beyond ≈ 5.6e102) or given.
            return Err(Error::new(
                "controller.poles / k1, k2, k3",
                format!(
                    "the gains k1 = {}, k2 = {}, k3 = {} are not all finite numbers",
                    crate::report::number(k1),
                    crate::report::number(k2),
                    crate::report::number(k3)
                ),
                "choose a triple pole p well below 1/plant.dt (e.g. poles = 8), or finite k1, k2, k3",
            ));
        }
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(Error::new(
                "controller.alpha",
                format!("α = {alpha} is outside (0, 1]"),
                "use α in (0, 1): 0.9 is the default for finite time; α = 1 is the exponential baseline",
            ));
        }
        if !is_hurwitz(k1, k2, k3) {
            return Err(Error::new(
                "controller.k1/k2/k3",
                format!("s³ + {k3} s² + {k2} s + {k1} is not Hurwitz (need k1, k2, k3 > 0 and k3·k2 > k1)"),
                "choose a triple pole p > 0: k3 = 3p, k2 = 3p², k1 = p³ (e.g. `poles = 8`)",
            ));
        }
        Ok(())
    }

    /// Numerical check of the proposition's "α close enough to 1" (DESIGN §4):
    /// simulate the bare chain e⃛ = w from e(0) = `e0` (RK4, 1e-4 s, `horizon`
    /// s) and report whether it converged (|e|, |ė|, |ë| all below 1e-9·(1 + e0))
    /// without the successive peaks of |e| growing. Returns the outcome.
    pub fn check_chain(&self, e0: f64, horizon: f64) -> ChainCheck {
        // 80 000 RK4 steps over the horizon (h = 1e-4 s over the 8 s of poles = 8).
        let steps = 80_000;
        let h = horizon / steps as f64;
        let f = |x: [f64; 3]| [x[1], x[2], self.w(x[0], x[1], x[2])];
        let mut x = [e0, 0.0, 0.0];
        let mut peaks: Vec<f64> = Vec::new();
        let (mut prev, mut prev2) = (e0.abs(), e0.abs());
        let floor = 1e-9 * (1.0 + e0.abs());
        let mut settled_at = None;
        for k in 0..steps {
            let add = |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
            let k1 = f(x);
            let k2 = f(add(x, k1, h / 2.0));
            let k3 = f(add(x, k2, h / 2.0));
            let k4 = f(add(x, k3, h));
            for i in 0..3 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if !x.iter().all(|v| v.is_finite()) {
                return ChainCheck {
                    converged: false,
                    growing: true,
                    settled_at: None,
                };
            }
            let a = x[0].abs();
            if prev > prev2 && prev > a && prev > floor {
                peaks.push(prev);
            }
            prev2 = prev;
            prev = a;
            let norm = x[0].abs().max(x[1].abs()).max(x[2].abs());
            if norm < floor {
                settled_at.get_or_insert((k + 1) as f64 * h);
            } else {
                settled_at = None;
            }
        }
        let growing = peaks.windows(2).any(|w| w[1] > w[0] * 1.0001);
        ChainCheck {
            converged: settled_at.is_some() && !growing,
            growing,
            settled_at,
        }
    }
}

impl FiniteTimeGains {
    /// The rate (1/s) of the linear chain's slowest pole: min |Re λ| over the
    /// roots of s³ + k3 s² + k2 s + k1 (p for a triple pole −p).
    pub fn slowest_rate(&self) -> f64 {
        let companion = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -self.k1, -self.k2, -self.k3);
        companion
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re.abs())
            .fold(f64::INFINITY, f64::min)
    }

    /// The horizon (s) over which [`FiniteTimeGains::check_chain`] decides
    /// convergence: 64 time constants of the slowest pole (8 s for
    /// `poles = 8`). A fixed horizon would refuse slow gains that converge:
    /// `poles = 1` needs about 30 s to come within 10⁻⁹ of rest.
    pub fn chain_horizon(&self) -> f64 {
        64.0 / self.slowest_rate()
    }

    /// [`FiniteTimeGains::check_chain`], remembered per (gains, e0, horizon)
    /// for the life of the process: a sweep sets up hundreds of runs with the
    /// same gains, and the check (80 000 RK4 steps) would otherwise be a sixth
    /// of each case's time. The check is a pure function of its inputs, so
    /// the memo cannot change a result.
    pub fn check_chain_memo(&self, e0: f64, horizon: f64) -> ChainCheck {
        use std::collections::HashMap;
        use std::sync::{Mutex, OnceLock};
        static MEMO: OnceLock<Mutex<HashMap<[u64; 6], ChainCheck>>> = OnceLock::new();
        let key = [self.k1, self.k2, self.k3, self.alpha, e0, horizon].map(f64::to_bits);
        let memo = MEMO.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(c) = memo.lock().expect("memo lock").get(&key) {
            return *c;
        }
        let c = self.check_chain(e0, horizon);
        memo.lock().expect("memo lock").insert(key, c);
        c
    }
}

impl FiniteTimeGains {
    /// Whether a run with these gains passes the chain check from `e0`: the
    /// test the refusal of α applies (over [`FiniteTimeGains::chain_horizon`],
    /// remembered), and the one every suggested replacement is held to.
    pub fn chain_converges(&self, e0: f64) -> bool {
        self.check_chain_memo(e0, self.chain_horizon()).converged
    }

    /// Whether these are a triple pole p = k3/3 (k2 = 3p², k1 = p³, to 1e-9),
    /// as `poles = p` gives: then a suggestion can be a value of `poles`.
    pub fn is_triple_pole(&self) -> bool {
        let t = FiniteTimeGains::triple_pole(self.k3 / 3.0, self.alpha);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        close(self.k1, t.k1) && close(self.k2, t.k2)
    }

    /// These gains with time scale `s`: k1 s³, k2 s², k3 s (the poles times s).
    pub fn scaled(&self, s: f64) -> FiniteTimeGains {
        FiniteTimeGains {
            k1: self.k1 * s * s * s,
            k2: self.k2 * s * s,
            k3: self.k3 * s,
            ..*self
        }
    }

    /// Where the chain does not converge with these gains: the largest time
    /// scale s ≤ 1 (to 0.5 %) at which the gains k1 s³, k2 s², k3 s — the
    /// poles times s — converge at the same α, from the same start `e0`;
    /// `None` if none down to s = 2⁻¹⁰. The chain is not invariant under a
    /// change of time scale (the exponents < 1 weigh each term's scale
    /// differently), so fast poles can fail at an α that slow ones pass.
    /// The bisection assumes the converging scales below the first one found
    /// are one interval; where they are not (α = 0.6, whose chain settles only
    /// near the end of the horizon and passes at scattered poles), it finds
    /// one edge, not necessarily the highest.
    pub fn convergent_scale(&self, e0: f64) -> Option<f64> {
        let at = |s: f64| self.scaled(s).chain_converges(e0);
        let mut hi = 1.0;
        let mut lo = (1..=10).map(|k| 0.5f64.powi(k)).find(|&s| {
            let ok = at(s);
            if !ok {
                hi = s;
            }
            ok
        })?;
        while hi / lo > 1.005 {
            let mid = (lo * hi).sqrt();
            if at(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }

    /// The scale to suggest where these gains are refused: the
    /// [`FiniteTimeGains::convergent_scale`] rounded down (see
    /// [`round_down_passing`]) to a value whose scaled gains pass the check
    /// themselves. Rounding to the nearest could print a value just past the
    /// edge, which the same check then refuses.
    pub fn suggested_scale(&self, e0: f64) -> Option<f64> {
        let s = self.convergent_scale(e0)?;
        round_down_passing(s, |c| self.scaled(c).chain_converges(e0))
    }

    /// For a triple pole (k3 = 3p, k2 = 3p², k1 = p³) the chain check
    /// refuses: the pole to suggest instead, the largest converging one
    /// below p (to 0.5 %) rounded down (see [`round_down_passing`]) to a
    /// value that `poles = …` passes with when entered — checked on
    /// [`FiniteTimeGains::triple_pole`] of that very number, as the scenario
    /// builds it. Rounding the edge to the nearest integer printed
    /// "poles ≈ 7" at α = 0.7, where 6.9 is refused. `None` for gains that
    /// are not a triple pole or where no slower pole converges.
    pub fn suggested_poles(&self, e0: f64) -> Option<f64> {
        if !self.is_triple_pole() {
            return None;
        }
        let p = self.k3 / 3.0;
        let s = self.convergent_scale(e0)?;
        round_down_passing(s * p, |c| {
            FiniteTimeGains::triple_pole(c, self.alpha).chain_converges(e0)
        })
    }
}

/// `limit` rounded down to two significant digits (three where two would
/// lose more than 5 %: 10.9 is 10.9, not 10), then, should that value not
/// pass `passes`, stepped down by its last digit, at most three times; `None`
/// if none of them passes (the passing values there are scattered, and a
/// number that happens to pass would be no advice). Down, never to the
/// nearest: `limit` is the last value known to pass, and the next one up may
/// not.
pub fn round_down_passing(limit: f64, passes: impl Fn(f64) -> bool) -> Option<f64> {
    if !(limit.is_finite() && limit > 0.0) {
        return None;
    }
    let unit = |digits: i32| 10f64.powi(limit.log10().floor() as i32 + 1 - digits);
    let mut step = unit(2);
    if (limit / step).floor() * step < 0.95 * limit {
        step = unit(3);
    }
    let top = (limit / step).floor();
    (0..4)
        .map(|i| crate::scenario::twelve_digits((top - i as f64) * step))
        .filter(|&c| c > 0.0 && c <= limit)
        .find(|&c| passes(c))
}

/// Outcome of [`FiniteTimeGains::check_chain`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainCheck {
    /// The chain settled below the floor (1e-9·(1 + e0)) within the horizon
    /// and its peaks did not grow.
    pub converged: bool,
    /// Successive peaks of |e| grew: the chain oscillates with growing amplitude.
    pub growing: bool,
    /// The time from which the state stayed below the floor.
    pub settled_at: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Poles of 500 at α = 0.9 do not converge from 5 cm, poles of 8 do:
    /// the bisection's scale s lands between a pole that converges (500 s)
    /// and one 3 % faster that does not.
    #[test]
    fn convergent_scale_brackets_the_fastest_converging_poles() {
        let fast = FiniteTimeGains::triple_pole(500.0, 0.9);
        let conv = |p: f64| {
            let g = FiniteTimeGains::triple_pole(p, 0.9);
            g.check_chain(0.05, g.chain_horizon()).converged
        };
        assert!(!conv(500.0) && conv(8.0));
        let s = fast.convergent_scale(0.05).expect("some slower poles converge");
        assert!(s < 1.0);
        assert!(conv(500.0 * s), "poles {}", 500.0 * s);
        assert!(!conv(500.0 * s * 1.03), "poles {}", 500.0 * s * 1.03);
    }

    /// The suggestion is rounded down, never up, to a short decimal within 5 %
    /// of the edge, and steps down where the rounded value does not pass.
    #[test]
    fn round_down_passing_stays_below_the_edge() {
        let all = |_: f64| true;
        assert_eq!(round_down_passing(6.58, all), Some(6.5));
        assert_eq!(round_down_passing(6.99, all), Some(6.9));
        assert_eq!(round_down_passing(10.97, all), Some(10.9)); // 10 would lose 9 %
        assert_eq!(round_down_passing(147.3, all), Some(140.0));
        assert_eq!(round_down_passing(0.8546, all), Some(0.85));
        assert_eq!(round_down_passing(6.58, |c| c < 6.45), Some(6.4));
        assert_eq!(round_down_passing(6.58, |_| false), None);
        assert_eq!(round_down_passing(f64::NAN, all), None);
    }

    #[test]
    fn exponent_chain_from_alpha() {
        let (a1, a2, a3) = exponents(0.9);
        assert!((a3 - 0.9).abs() < 1e-15);
        assert!((a2 - 0.9 / 1.1).abs() < 1e-15);
        // Homogeneity (Bhat & Bernstein): a_{i-1} = a_i a_{i+1} / (2 a_{i+1} − a_i) with a4 = 1.
        assert!((a2 - a3 * 1.0 / (2.0 * 1.0 - a3)).abs() < 1e-15);
        assert!((a1 - a2 * a3 / (2.0 * a3 - a2)).abs() < 1e-15);
        assert!(a1 < a2 && a2 < a3 && a3 < 1.0);
        assert_eq!(exponents(1.0), (1.0, 1.0, 1.0));
    }

    #[test]
    fn hurwitz_check() {
        let g = FiniteTimeGains::triple_pole(8.0, 0.9);
        assert_eq!((g.k1, g.k2, g.k3), (512.0, 192.0, 24.0));
        assert!(is_hurwitz(512.0, 192.0, 24.0));
        assert!(!is_hurwitz(1.0, 1.0, 1.0)); // k3 k2 = k1: a pair of imaginary roots
        assert!(!is_hurwitz(10.0, 1.0, 1.0));
        assert!(!is_hurwitz(-1.0, 3.0, 3.0));
        assert!(
            FiniteTimeGains {
                k1: 10.0,
                k2: 1.0,
                k3: 1.0,
                alpha: 0.9
            }
            .validate()
            .is_err()
        );
    }

    #[test]
    fn alpha_out_of_range_is_refused() {
        for alpha in [0.0, -0.5, 1.2, f64::NAN] {
            let e = FiniteTimeGains::triple_pole(8.0, alpha).validate().unwrap_err();
            assert!(
                e.to_string().contains("controller.alpha") || e.to_string().contains("finite"),
                "{e}"
            );
        }
        assert!(FiniteTimeGains::triple_pole(8.0, 1.0).validate().is_ok());
    }

    /// DESIGN §4: poles at −8, α = 0.9 and 0.8 converge; α = 0.7 oscillates
    /// with growing amplitude. α = 1 converges only exponentially: it does not
    /// reach 1e-9 relative in 2 s (e⁻⁸ᵗ·t² ≈ 4e-7 at 2 s).
    /// The convergence check scales with the poles: over 64 of the slowest
    /// pole's time constants, α close to 1 converges at every pole (with the
    /// fixed 8 s horizon every α < 1 was refused for poles ≤ 1.6 as "does not
    /// converge", while α = 1 was accepted). The window's lower edge moves
    /// with p (the chain of another pole is not a dilation of this one for
    /// α < 1), so only α ≥ 0.9 is asserted here; 0.7 at p = 8 is refused below.
    #[test]
    fn alpha_near_one_converges_at_every_pole() {
        for p in [0.5, 1.0, 1.6, 8.0, 40.0] {
            let rate = FiniteTimeGains::triple_pole(p, 0.9).slowest_rate();
            assert!((rate - p).abs() < 1e-4 * p, "p = {p}: slowest rate {rate}");
            for alpha in [0.999, 0.99, 0.95, 0.9] {
                let g = FiniteTimeGains::triple_pole(p, alpha);
                let c = g.check_chain(0.05, g.chain_horizon());
                assert!(c.converged, "p = {p}, α = {alpha}: {c:?}");
            }
        }
        // Distinct poles: the slowest one sets the rate ((s+1)(s+2)(s+3)).
        let g = FiniteTimeGains {
            k1: 6.0,
            k2: 11.0,
            k3: 6.0,
            alpha: 0.9,
        };
        assert!((g.slowest_rate() - 1.0).abs() < 1e-9, "{}", g.slowest_rate());
    }

    #[test]
    fn bare_chain_alpha_window_matches_design() {
        for (alpha, ok) in [(0.9, true), (0.8, true), (0.7, false)] {
            let c = FiniteTimeGains::triple_pole(8.0, alpha).check_chain(0.05, 6.0);
            assert_eq!(c.converged, ok, "α = {alpha}: {c:?}");
            if !ok {
                assert!(c.growing);
            }
        }
        let lin = FiniteTimeGains::triple_pole(8.0, 1.0).check_chain(0.05, 2.0);
        assert!(!lin.converged && !lin.growing, "{lin:?}");
    }
}
