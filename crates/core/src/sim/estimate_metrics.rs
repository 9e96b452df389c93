//! How closely a controller's dry-friction estimate F̂_fc (6.11) follows the plant's F_fc over a
//! run, per cylinder: the `friction_estimate.*` metrics of [`crate::sim::RunMetrics`].
//!
//! - `rms_F_fc_N.<k>` = √mean(F_fc²) and `rms_error_N.<k>` = √mean((F̂_fc − F_fc)²) (N);
//! - `relative_rms_error.<k>` = rms_error / rms_F_fc (NaN when F_fc is zero throughout);
//! - `correlation.<k>`: Pearson's, mean((F_fc − mean F_fc)(F̂_fc − mean F̂_fc)) / (σ σ̂), NaN when
//!   either is constant.
//!
//! A single run ([`estimate_metrics`]) computes them from the recorded channels as NumPy does over
//! the (n_t × n_cyl) arrays, so the values are the ones the Python package reported to the last bit:
//! a mean is the sum down a column in row order over n, the correlation comes from the centred
//! samples (two passes). A streaming run ([`EstimateSums`], Monte-Carlo batches) keeps running sums
//! only: the same sums for the two rms values, and for the correlation sums of the samples shifted by
//! the first one (one pass; a constant column stays exactly zero), equal to rounding.

use crate::MAX_CYL;

/// The metric name of statistic `stat` of cylinder `k`.
fn name(stat: &str, k: usize) -> String {
    format!("friction_estimate.{stat}.{k}")
}

/// The four statistics of one cylinder, named, into `out`.
fn emit(k: usize, rms: f64, err: f64, corr: f64, out: &mut Vec<(String, f64)>) {
    out.push((name("rms_F_fc_N", k), rms));
    out.push((name("rms_error_N", k), err));
    out.push((name("relative_rms_error", k), if rms > 0.0 { err / rms } else { f64::NAN }));
    out.push((name("correlation", k), corr));
}

/// Pearson's correlation from the centred second moments (NaN unless both spreads are positive).
fn pearson(cov: f64, var_f: f64, var_h: f64) -> f64 {
    let (sf, sh) = (var_f.sqrt(), var_h.sqrt());
    if sf > 0.0 && sh > 0.0 {
        cov / (sf * sh)
    } else {
        f64::NAN
    }
}

/// The metrics of a finished run from its channels `f_fc` and `f_fc_hat` (row-major, `nc` columns,
/// the same number of rows), two passes as NumPy (module docs); nothing when either is empty.
pub fn estimate_metrics(f_fc: &[f64], f_fc_hat: &[f64], nc: usize, out: &mut Vec<(String, f64)>) {
    if nc == 0 || f_fc.is_empty() || f_fc.len() != f_fc_hat.len() || !f_fc.len().is_multiple_of(nc) {
        return;
    }
    let n = (f_fc.len() / nc) as f64;
    let rows = || f_fc.chunks_exact(nc).zip(f_fc_hat.chunks_exact(nc));
    // first pass: Σ F², Σ (F̂ − F)², Σ F, Σ F̂, each down its column in row order
    let (mut s_f2, mut s_e2, mut s_f, mut s_h) = ([0.0; MAX_CYL], [0.0; MAX_CYL], [0.0; MAX_CYL], [0.0; MAX_CYL]);
    for (f, h) in rows() {
        for k in 0..nc {
            s_f2[k] += f[k] * f[k];
            s_e2[k] += (h[k] - f[k]) * (h[k] - f[k]);
            s_f[k] += f[k];
            s_h[k] += h[k];
        }
    }
    let (mean_f, mean_h): (Vec<f64>, Vec<f64>) = (0..nc).map(|k| (s_f[k] / n, s_h[k] / n)).unzip();
    // second pass: the centred moments
    let (mut c_ff, mut c_hh, mut c_fh) = ([0.0; MAX_CYL], [0.0; MAX_CYL], [0.0; MAX_CYL]);
    for (f, h) in rows() {
        for k in 0..nc {
            let (df, dh) = (f[k] - mean_f[k], h[k] - mean_h[k]);
            c_ff[k] += df * df;
            c_hh[k] += dh * dh;
            c_fh[k] += df * dh;
        }
    }
    for k in 0..nc {
        emit(k, (s_f2[k] / n).sqrt(), (s_e2[k] / n).sqrt(), pearson(c_fh[k] / n, c_ff[k] / n, c_hh[k] / n), out);
    }
}

/// Running sums of a streaming run (module docs): memory independent of the run's length.
#[derive(Debug, Clone, Default)]
pub struct EstimateSums {
    nc: usize,
    n: usize,
    s_f2: [f64; MAX_CYL],
    s_e2: [f64; MAX_CYL],
    /// The first sample (F, F̂), the shift of the correlation's sums.
    shift: [(f64, f64); MAX_CYL],
    s_a: [f64; MAX_CYL],
    s_b: [f64; MAX_CYL],
    s_aa: [f64; MAX_CYL],
    s_bb: [f64; MAX_CYL],
    s_ab: [f64; MAX_CYL],
}

impl EstimateSums {
    /// Fold one sample in (`f_fc`, `f_fc_hat`: one value per cylinder); a sample without both is skipped.
    pub fn push(&mut self, f_fc: &[f64], f_fc_hat: &[f64]) {
        let nc = f_fc.len().min(MAX_CYL);
        if nc == 0 || f_fc_hat.len() != f_fc.len() {
            return;
        }
        if self.n == 0 {
            self.nc = nc;
            for k in 0..nc {
                self.shift[k] = (f_fc[k], f_fc_hat[k]);
            }
        }
        self.n += 1;
        for k in 0..self.nc {
            let (f, h) = (f_fc[k], f_fc_hat[k]);
            self.s_f2[k] += f * f;
            self.s_e2[k] += (h - f) * (h - f);
            let (a, b) = (f - self.shift[k].0, h - self.shift[k].1);
            self.s_a[k] += a;
            self.s_b[k] += b;
            self.s_aa[k] += a * a;
            self.s_bb[k] += b * b;
            self.s_ab[k] += a * b;
        }
    }

    /// The metrics, named as [`estimate_metrics`] names them; nothing when no sample had both channels.
    pub fn emit(&self, out: &mut Vec<(String, f64)>) {
        if self.n == 0 {
            return;
        }
        let n = self.n as f64;
        for k in 0..self.nc {
            let (ma, mb) = (self.s_a[k] / n, self.s_b[k] / n);
            // a constant column has every shifted sample, hence its spread, exactly zero
            let var = |s2: f64, m: f64| (s2 / n - m * m).max(0.0);
            let corr = pearson(self.s_ab[k] / n - ma * mb, var(self.s_aa[k], ma), var(self.s_bb[k], mb));
            emit(k, (self.s_f2[k] / n).sqrt(), (self.s_e2[k] / n).sqrt(), corr, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn get(out: &[(String, f64)], n: &str) -> f64 {
        out.iter().find(|(k, _)| k == n).map(|(_, v)| *v).unwrap_or_else(|| panic!("no metric {n}"))
    }

    /// Pearson's correlation, the textbook formula, term by term.
    fn corr(f: &[f64], h: &[f64]) -> f64 {
        let n = f.len() as f64;
        let (mf, mh) = (f.iter().sum::<f64>() / n, h.iter().sum::<f64>() / n);
        let cov: f64 = f.iter().zip(h).map(|(a, b)| (a - mf) * (b - mh)).sum();
        let vf: f64 = f.iter().map(|a| (a - mf).powi(2)).sum();
        let vh: f64 = h.iter().map(|b| (b - mh).powi(2)).sum();
        cov / (vf * vh).sqrt()
    }

    /// The metrics of the channels `f`, `h` (`nc` columns) in both modes: (single run, streaming).
    fn both_modes(f: &[f64], h: &[f64], nc: usize) -> [Vec<(String, f64)>; 2] {
        let mut single = Vec::new();
        estimate_metrics(f, h, nc, &mut single);
        let mut sums = EstimateSums::default();
        for (a, b) in f.chunks_exact(nc).zip(h.chunks_exact(nc)) {
            sums.push(a, b);
        }
        let mut streaming = Vec::new();
        sums.emit(&mut streaming);
        [single, streaming]
    }

    #[test]
    fn a_known_pair_of_columns() {
        // cylinder 0: F = (1, −1, 1, −1), F̂ = F/2: rms 1, error rms 1/2, correlation 1;
        // cylinder 1: F = (0, 2, 0, 2), F̂ = 2 − F: rms √2, error rms 2, correlation −1
        let f = [1.0, 0.0, -1.0, 2.0, 1.0, 0.0, -1.0, 2.0];
        let h = [0.5, 2.0, -0.5, 0.0, 0.5, 2.0, -0.5, 0.0];
        for out in &both_modes(&f, &h, 2) {
            assert_eq!(out.len(), 8);
            assert_eq!(get(out, "friction_estimate.rms_F_fc_N.0"), 1.0);
            assert_eq!(get(out, "friction_estimate.rms_error_N.0"), 0.5);
            assert_eq!(get(out, "friction_estimate.relative_rms_error.0"), 0.5);
            assert!((get(out, "friction_estimate.correlation.0") - 1.0).abs() < 1e-15);
            assert_eq!(get(out, "friction_estimate.rms_F_fc_N.1"), 2f64.sqrt());
            assert_eq!(get(out, "friction_estimate.rms_error_N.1"), 2.0);
            assert!((get(out, "friction_estimate.correlation.1") + 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn a_constant_column_has_no_correlation_and_a_zero_one_no_relative_error() {
        let f = [0.0, 3.0, 0.0, 3.0, 0.0, 3.0];
        let h = [1.0, 3.0, 2.0, 3.0, 4.0, 3.0];
        for out in &both_modes(&f, &h, 2) {
            assert!(get(out, "friction_estimate.relative_rms_error.0").is_nan()); // F_fc ≡ 0
            assert!(get(out, "friction_estimate.correlation.0").is_nan());
            assert!(get(out, "friction_estimate.correlation.1").is_nan()); // both constant
            assert_eq!(get(out, "friction_estimate.rms_error_N.1"), 0.0);
        }
    }

    #[test]
    fn nothing_without_both_channels() {
        let mut out = Vec::new();
        estimate_metrics(&[1.0, 2.0], &[], 2, &mut out);
        estimate_metrics(&[], &[], 2, &mut out);
        EstimateSums::default().emit(&mut out);
        let mut sums = EstimateSums::default();
        sums.push(&[1.0, 2.0], &[]);
        sums.emit(&mut out);
        assert!(out.is_empty());
    }

    proptest! {
        /// Both modes against the textbook formulas (and each other) on random runs: the rms values
        /// to rounding, the correlation to 1e-9 (the one-pass sums of the streaming mode lose a few
        /// digits when a column's mean dwarfs its spread; here the mean is up to 10× the spread).
        #[test]
        fn both_modes_agree_with_the_formulas(n in 2usize..200, seed in any::<u64>(), offset in -10.0f64..10.0) {
            let mut state = seed | 1;
            let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5 };
            let nc = 3;
            let f: Vec<f64> = (0..n * nc).map(|_| 100.0 * (next() + offset)).collect();
            let h: Vec<f64> = f.iter().map(|v| 0.8 * v + 30.0 * next()).collect();
            let [single, streaming] = both_modes(&f, &h, nc);
            for k in 0..nc {
                let col = |v: &[f64]| -> Vec<f64> { (0..n).map(|r| v[r * nc + k]).collect() };
                let (fk, hk) = (col(&f), col(&h));
                let rms = (fk.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
                let err = (fk.iter().zip(&hk).map(|(a, b)| (b - a).powi(2)).sum::<f64>() / n as f64).sqrt();
                let c = corr(&fk, &hk);
                for out in [&single, &streaming] {
                    prop_assert!((get(out, &name("rms_F_fc_N", k)) - rms).abs() <= 1e-12 * rms);
                    prop_assert!((get(out, &name("rms_error_N", k)) - err).abs() <= 1e-12 * err);
                    prop_assert!((get(out, &name("relative_rms_error", k)) - err / rms).abs() <= 1e-12 * err / rms);
                    prop_assert!((get(out, &name("correlation", k)) - c).abs() <= 1e-9, "{} vs {c}", get(out, &name("correlation", k)));
                }
            }
        }
    }
}
