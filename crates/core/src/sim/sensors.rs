//! Real-world sensors and links of the rig (thesis Section 8.1): encoder
//! quantization, velocity by filtered numerical differentiation, seeded
//! Gaussian noise, and a fixed delay line for the network between the two
//! workstations. All are discrete-time, driven once per controller sample,
//! allocation-free, and reproducible from a seed.

use serde::{Deserialize, Serialize};

/// xoshiro256++ pseudo-random generator, seeded through SplitMix64 (a small,
/// well-tested generator with a 2²⁵⁶ − 1 period; reproducible across machines).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// Generator for `seed` (any value, 0 included).
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Rng { s: [next(), next(), next(), next()] }
    }

    /// Next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform on (0, 1) (never 0, so that ln is finite).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller; one of the pair is used, so that every
    /// draw consumes exactly two uniforms and streams stay aligned).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// An incremental encoder of resolution `res` (m) read relative to its zero:
/// res · round(x/res); `res = 0` is an ideal sensor.
#[inline]
pub fn quantize(x: f64, res: f64) -> f64 {
    if res > 0.0 {
        res * (x / res).round()
    } else {
        x
    }
}

/// A cable encoder whose zero is at `zero` (m), with relative scale error
/// `scale_error` (the cable drum's effective radius is off by that fraction,
/// thesis Section 8.1) and resolution `res`: it reads
/// zero + res · round((1 + scale_error)(x − zero)/res).
#[inline]
pub fn encoder(x: f64, zero: f64, res: f64, scale_error: f64) -> f64 {
    zero + quantize((1.0 + scale_error) * (x - zero), res)
}

/// Velocity by filtered numerical differentiation: the backward difference
/// through a first-order low-pass with cut-off f_c, discretized exactly for
/// a held difference: v_k = a v_{k−1} + (1 − a)(x_k − x_{k−1})/T, a = e^{−2πf_c T}.
/// Its state (last position, filtered velocity) is explicit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredDifference {
    /// Filter pole a.
    pub a: f64,
    /// Sample period T (s).
    pub period: f64,
    /// Last position.
    pub last: f64,
    /// Filtered velocity.
    pub v: f64,
}

impl FilteredDifference {
    /// Filter with cut-off `cutoff_hz` at `period`, started at rest at `x0`.
    pub fn new(cutoff_hz: f64, period: f64, x0: f64) -> Self {
        FilteredDifference { a: (-2.0 * std::f64::consts::PI * cutoff_hz * period).exp(), period, last: x0, v: 0.0 }
    }

    /// Feed the sample x_k, return v_k.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let d = (x - self.last) / self.period;
        self.last = x;
        self.v = self.a * self.v + (1.0 - self.a) * d;
        self.v
    }
}

/// Largest network delay in samples.
pub const MAX_DELAY: usize = 64;

/// A message a workstation sends: its encoder position and velocity, its
/// chamber pressures and (workstation 1) the load cell.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Message {
    /// Piston position (m).
    pub x: f64,
    /// Piston speed (m/s).
    pub v: f64,
    /// Blind-side pressure (Pa).
    pub p_in: f64,
    /// Rod-side pressure (Pa).
    pub p_out: f64,
    /// Load-cell force (N).
    pub load: f64,
}

/// A delay of `d` samples (d = 0 passes through): a fixed ring buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayLine {
    buf: [Message; MAX_DELAY + 1],
    head: usize,
    d: usize,
}

impl DelayLine {
    /// A delay of `d` samples (≤ [`MAX_DELAY`]), pre-filled with `fill` (what
    /// the receiver holds before the first message arrives).
    pub fn new(d: usize, fill: Message) -> crate::error::Result<Self> {
        if d > MAX_DELAY {
            return Err(crate::error::Error::config("network_delay", format!("at most {MAX_DELAY} samples, got {d}")));
        }
        Ok(DelayLine { buf: [fill; MAX_DELAY + 1], head: 0, d })
    }

    /// Every slot of the ring buffer (the d messages in flight and the slot
    /// written next), e.g. to read or set the loop's state.
    pub fn slots(&self) -> &[Message] {
        &self.buf[..self.d + 1]
    }

    /// [`DelayLine::slots`], mutable.
    pub fn slots_mut(&mut self) -> &mut [Message] {
        &mut self.buf[..self.d + 1]
    }

    /// Send the message of this sample, receive the one sent `d` samples ago.
    #[inline]
    pub fn push(&mut self, m: Message) -> Message {
        let n = self.d + 1;
        self.buf[self.head] = m;
        let out = self.buf[(self.head + n - self.d) % n];
        self.head = (self.head + 1) % n;
        out
    }
}

/// Sensor settings of the rig (defaults: thesis Section 8.1 where it says;
/// noise levels are assumptions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Encoder resolution (m, in [0, 0.1]); 0 = ideal. 0.038 mm (1024 counts/rev).
    #[serde(default = "d_res")]
    pub encoder_resolution: f64,
    /// Relative scale error of each actuator's cable encoder (dimensionless;
    /// the reading is (1 + ε_i)·(x_i − x_i⁰) from its zero). Section 8.1:
    /// "relative errors of about 0.5 % and 0.2 %, for Actuators 1 and 2"
    /// (a fixed calibration error per encoder; its sign is not printed).
    /// Default (0.005, 0.002); (0, 0) = exact scale; each |ε_i| < 0.5.
    #[serde(default = "d_scale")]
    pub encoder_scale_error: [f64; 2],
    /// Cut-off of the velocity filter (Hz, in [0, 1e5]); 0 = ideal velocity sensor.
    #[serde(default = "d_cutoff")]
    pub velocity_cutoff_hz: f64,
    /// Pressure-transducer noise, standard deviation (Pa, in [0, 1e8]).
    #[serde(default = "d_pnoise")]
    pub pressure_noise: f64,
    /// Load-cell noise, standard deviation (N, in [0, 1e7]).
    #[serde(default = "d_fnoise")]
    pub load_cell_noise: f64,
    /// Seed of the noise.
    #[serde(default)]
    pub seed: u64,
}

fn d_res() -> f64 {
    0.038e-3
}
fn d_scale() -> [f64; 2] {
    [0.005, 0.002]
}
fn d_cutoff() -> f64 {
    50.0
}
fn d_pnoise() -> f64 {
    20e3
}
fn d_fnoise() -> f64 {
    2.0
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig { encoder_resolution: d_res(), encoder_scale_error: d_scale(), velocity_cutoff_hz: d_cutoff(), pressure_noise: d_pnoise(), load_cell_noise: d_fnoise(), seed: 0 }
    }
}

impl SensorConfig {
    /// Ideal sensors (no quantization, exact velocity, no noise).
    pub fn ideal() -> Self {
        SensorConfig { encoder_resolution: 0.0, encoder_scale_error: [0.0; 2], velocity_cutoff_hz: 0.0, pressure_noise: 0.0, load_cell_noise: 0.0, seed: 0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_reproducible_and_normal() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let xa: Vec<u64> = (0..10).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..10).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..10).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        let n = 200_000;
        let mut r = Rng::new(1);
        let v: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // 5 standard errors: mean ± 5/√n, variance ± 5√(2/n)
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(), "{var}");
        let frac_beyond_2 = v.iter().filter(|x| x.abs() > 2.0).count() as f64 / n as f64;
        assert!((frac_beyond_2 - 0.0455).abs() < 0.003, "{frac_beyond_2}");
    }

    #[test]
    fn quantization_error_is_bounded() {
        let res = 0.038e-3;
        for k in 0..1000 {
            let x = -0.05 + k as f64 * 1.234e-4;
            let q = quantize(x, res);
            assert!((q - x).abs() <= 0.5 * res + 1e-15);
            assert!(((q / res).round() - q / res).abs() < 1e-9);
        }
        assert_eq!(quantize(0.123, 0.0), 0.123);
    }

    /// The encoder reads (1 + ε)(x − zero) from its zero, quantized; ε = 0 and res = 0 is exact.
    #[test]
    fn encoder_scale_error_scales_the_travel_from_the_zero() {
        let (zero, res) = (0.2, 0.038e-3);
        assert_eq!(encoder(0.3, zero, 0.0, 0.0), 0.3);
        assert_eq!(encoder(zero, zero, res, 0.005), zero);
        for k in 0..200 {
            let x = 0.1 + k as f64 * 1.1e-3;
            let exact = zero + 1.005 * (x - zero);
            assert!((encoder(x, zero, 0.0, 0.005) - exact).abs() < 1e-15);
            assert!((encoder(x, zero, res, 0.005) - exact).abs() <= 0.5 * res + 1e-15);
        }
        // 0.12 m of travel reads 0.6 mm long with ε = +0.5 %, 0.6 mm short with −0.5 %
        assert!((encoder(zero + 0.12, zero, 0.0, 0.005) - zero - 0.12 - 0.6e-3).abs() < 1e-12);
        assert!((encoder(zero + 0.12, zero, 0.0, -0.005) - zero - 0.12 + 0.6e-3).abs() < 1e-12);
        // defaults from Section 8.1; ideal sensors have none
        assert_eq!(SensorConfig::default().encoder_scale_error, [0.005, 0.002]);
        assert_eq!(SensorConfig::ideal().encoder_scale_error, [0.0, 0.0]);
        let c: SensorConfig = serde_json::from_str(r#"{"encoder_scale_error": [-0.005, 0.002]}"#).unwrap();
        assert_eq!(c.encoder_scale_error, [-0.005, 0.002]);
    }

    /// On a ramp the filtered difference settles to the slope; its step
    /// response is 1 − a^k.
    #[test]
    fn filtered_difference_tracks_a_ramp() {
        let (t, slope) = (1e-3, 0.07);
        let mut f = FilteredDifference::new(50.0, t, 0.0);
        let mut v = 0.0;
        for k in 1..=400 {
            v = f.step(slope * k as f64 * t);
            if k == 1 {
                assert!((v - (1.0 - f.a) * slope).abs() < 1e-12);
            }
        }
        assert!((v - slope).abs() < 1e-9 * slope);
    }

    #[test]
    fn delay_line_delays_by_d_samples() {
        for d in [0usize, 1, 3] {
            let mut line = DelayLine::new(d, Message::default()).unwrap();
            for k in 0..10 {
                let m = Message { x: k as f64, ..Default::default() };
                let got = line.push(m);
                let want = if k >= d { (k - d) as f64 } else { 0.0 };
                assert_eq!(got.x, want, "d = {d}, k = {k}");
            }
        }
        assert!(DelayLine::new(MAX_DELAY + 1, Message::default()).is_err());
    }
}
