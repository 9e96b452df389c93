//! The report segments of a reference: the time intervals its metrics are
//! given for (steps, motion and hold, the sine's frequencies).

use crate::control::reference::trajectory::{Kind, Reference};

/// Length of the "start transient" reported separately for the sine (s, SPEC §6).
pub const START_TRANSIENT: f64 = 1.0;

impl Reference {
    /// Time intervals (start, end, label) for reporting metrics per segment:
    /// - `step`/`steps`: one per pose, `"step 1"`, `"step 2"`, …; the last lasts
    ///   to the end of the run (∞ here);
    /// - `ptp`: `(t0, t0 + T, "motion")`, `(t0 + T, ∞, "hold")`, preceded by
    ///   `(0, t0, "rest")` when t0 > 0;
    /// - `sine`: `(0, 1, "start transient")` (the first [`START_TRANSIENT`]
    ///   seconds, cut at the end of the first segment), then one interval per
    ///   segment labelled by its frequency, e.g. `"0.2 Hz"` (the first one
    ///   starting after the transient; a repeated label gets a suffix `" (2)"`, …);
    ///   the report's sine metrics end at the last segment (no hold interval);
    /// - `travel`: `(0, T, "<f> Hz")`, `(T, ∞, "hold")`.
    pub fn segments(&self) -> Vec<(f64, f64, String)> {
        match &self.kind {
            // the last step lasts to the end of the run (as the ptp hold)
            Kind::Steps(s) => (0..s.times.len())
                .map(|k| (s.times[k], s.times.get(k + 1).copied().unwrap_or(f64::INFINITY), format!("step {}", k + 1)))
                .collect(),
            Kind::Ptp(p) => {
                let t1 = p.t0 + p.duration();
                let mut out = Vec::with_capacity(3);
                if p.t0 > 0.0 {
                    out.push((0.0, p.t0, "rest".to_string()));
                }
                out.push((p.t0, t1, "motion".to_string()));
                out.push((t1, f64::INFINITY, "hold".to_string()));
                out
            }
            Kind::Sine(sine) => {
                let segs = &sine.segs;
                let transient_end = START_TRANSIENT.min(segs[0].t_end);
                let mut out = vec![(0.0, transient_end, "start transient".to_string())];
                let mut labels: Vec<String> = Vec::with_capacity(segs.len());
                for s in segs {
                    let base = format!("{} Hz", s.freq);
                    let seen = labels.iter().filter(|l| **l == base).count();
                    let label = if seen == 0 { base.clone() } else { format!("{base} ({})", seen + 1) };
                    labels.push(base);
                    let t_start = s.t_start.max(transient_end);
                    if s.t_end > t_start {
                        out.push((t_start, s.t_end, label));
                    }
                }
                out
            }
            Kind::Travel(r) => vec![(0.0, r.t_end, format!("{} Hz", r.freq)), (r.t_end, f64::INFINITY, "hold".to_string())],
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::control::reference::test_util::{spec_ptp, spec_sine};
    use crate::control::reference::{Reference, ReferenceConfig};

    #[test]
    fn ptp_segments() {
        let r = Reference::new(&spec_ptp()).unwrap();
        let t = r.duration_hint();
        assert_eq!(r.segments(), vec![(0.0, t, "motion".to_string()), (t, f64::INFINITY, "hold".to_string())]);
    }

    #[test]
    fn sine_segments() {
        let r = Reference::new(&spec_sine()).unwrap();
        assert_eq!(
            r.segments(),
            vec![
                (0.0, 1.0, "start transient".to_string()),
                (1.0, 10.0, "0.2 Hz".to_string()),
                (10.0, 15.0, "1 Hz".to_string())
            ]
        );
        // first segment shorter than the transient; repeated frequency
        let cfg = ReferenceConfig::Sine {
            center: [0.0; 3],
            axis: [1.0, 0.0, 0.0],
            amplitudes: vec![0.01, 0.02, 0.01],
            frequencies: vec![2.0, 1.0, 2.0],
            periods: vec![1.0, 1.0, 2.0],
        };
        let seg = Reference::new(&cfg).unwrap().segments();
        assert_eq!(
            seg,
            vec![
                (0.0, 0.5, "start transient".to_string()),
                (0.5, 1.5, "1 Hz".to_string()),
                (1.5, 2.5, "2 Hz (2)".to_string())
            ]
        );
    }
}
