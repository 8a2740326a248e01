//! Finite time, shown rather than claimed (DESIGN §5): the error envelope
//! E(t) = max_{τ ≥ t} ‖e(τ)‖ and the time it spends in each decade.
//! Finite-time convergence: the time per decade falls from decade to decade
//! (homogeneity of negative degree); exponential convergence: it stays
//! roughly constant (ln 10 / decay rate).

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

/// The decades the envelope crosses completely, from `top` (m) downwards,
/// stopping at the first level it never reaches (the floor).
pub fn decade_times(t: &[f64], norms: &[f64], top: f64) -> Vec<Decade> {
    let env = envelope(norms);
    let mut out = Vec::new();
    let mut level = top;
    let Some(mut t_prev) = crossing(t, &env, level) else {
        return out;
    };
    loop {
        let next = level / 10.0;
        match crossing(t, &env, next) {
            Some(tn) => {
                out.push(Decade {
                    from: level,
                    to: next,
                    duration: tn - t_prev,
                });
                t_prev = tn;
                level = next;
            }
            None => return out,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn envelope_is_the_running_max_from_the_right() {
        assert_eq!(envelope(&[3.0, 1.0, 2.0, 0.5]), vec![3.0, 2.0, 2.0, 0.5]);
    }
}
