//! Constant-velocity Kalman filter, one independent (position, velocity) pair per state coordinate.
//!
//! The tracker's state coordinates (shape-PCA coefficients and the similarity pose) are decorrelated by
//! construction (PCA modes are uncorrelated; pose and shape are separated by the Procrustes alignment),
//! so the full filter with diagonal process and measurement noise factorises into these 2×2 filters
//! exactly. Process noise is the discrete white-acceleration model: per frame
//! `Q = q² [[1/4, 1/2], [1/2, 1]]`; the measurement is the coordinate itself with variance `r²`.

/// One coordinate's filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CvFilter {
    pub x: f64,
    pub v: f64,
    /// Covariance [[pxx, pxv], [pxv, pvv]].
    pub pxx: f64,
    pub pxv: f64,
    pub pvv: f64,
}

impl CvFilter {
    /// Starts at a measured value with its measurement variance `r2`, velocity unknown (`v2`).
    pub fn new(x: f64, r2: f64, v2: f64) -> Self {
        CvFilter { x, v: 0.0, pxx: r2, pxv: 0.0, pvv: v2 }
    }

    /// Advances one frame with acceleration noise standard deviation `q`.
    pub fn predict(&mut self, q: f64) {
        let q2 = q * q;
        self.x += self.v;
        self.pxx += 2.0 * self.pxv + self.pvv + 0.25 * q2;
        self.pxv += self.pvv + 0.5 * q2;
        self.pvv += q2;
    }

    /// The innovation `z − x` and its variance `pxx + r2`.
    pub fn innovation(&self, z: f64, r2: f64) -> (f64, f64) {
        (z - self.x, self.pxx + r2)
    }

    /// Like [`CvFilter::update`], but first inflates the prior covariance when the innovation is
    /// improbable under the constant-velocity model (an acceleration the process noise does not cover):
    /// with `nis = ν²/S > gate`, `P ← P · nis/gate` (a fading-memory adaptive filter), so the filter
    /// trusts the measurement more during a manoeuvre and smooths fully when the motion is steady.
    /// `gate ≤ 0` turns the adaptation off. Returns the inflation factor applied (1 = none).
    pub fn update_adaptive(&mut self, z: f64, r2: f64, gate: f64) -> f64 {
        let (nu, s) = self.innovation(z, r2);
        let nis = nu * nu / s;
        let mut k = 1.0;
        if gate > 0.0 && nis > gate && nis.is_finite() {
            k = nis / gate;
            self.pxx *= k;
            self.pxv *= k;
            self.pvv *= k;
        }
        self.update(z, r2);
        k
    }

    /// Incorporates a measurement `z` with variance `r2`.
    pub fn update(&mut self, z: f64, r2: f64) {
        let (nu, s) = self.innovation(z, r2);
        let (kx, kv) = (self.pxx / s, self.pxv / s);
        self.x += kx * nu;
        self.v += kv * nu;
        let (pxx, pxv, pvv) = (self.pxx, self.pxv, self.pvv);
        self.pxx = (1.0 - kx) * pxx;
        self.pxv = (1.0 - kx) * pxv;
        self.pvv = pvv - kv * pxv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_a_ramp_and_smooths_noise() {
        // A ramp with alternating ±1 noise: the filtered estimate settles on the ramp and its velocity.
        let mut f = CvFilter::new(0.0, 1.0, 10.0);
        let mut err = 0.0;
        for t in 1..200 {
            f.predict(0.01);
            let z = 0.5 * t as f64 + if t % 2 == 0 { 1.0 } else { -1.0 };
            f.update(z, 1.0);
            if t > 100 {
                err += (f.x - 0.5 * t as f64).abs();
            }
        }
        assert!(err / 99.0 < 0.3, "mean error {}", err / 99.0);
        assert!((f.v - 0.5).abs() < 0.02, "{f:?}");
        assert!(f.pxx > 0.0 && f.pvv > 0.0 && f.pxx * f.pvv >= f.pxv * f.pxv);
    }

    /// A still target that starts moving fast: the adaptive update catches up in far fewer frames than
    /// the plain one, and on the still part (no manoeuvre) both give the same estimate.
    #[test]
    fn adaptive_update_cuts_lag_on_a_manoeuvre() {
        let run = |gate: f64| {
            let mut f = CvFilter::new(0.0, 1.0, 1e-4);
            let mut lag_sum = 0.0;
            let mut still = Vec::new();
            for t in 1..60 {
                f.predict(0.01);
                let truth = if t < 30 { 0.0 } else { 3.0 * (t - 30) as f64 };
                let z = truth + if t % 2 == 0 { 0.5 } else { -0.5 };
                f.update_adaptive(z, 1.0, gate);
                if t < 30 {
                    still.push(f.x);
                } else if t < 40 {
                    lag_sum += (truth - f.x).abs();
                }
            }
            (lag_sum / 10.0, still)
        };
        let (lag_plain, still_plain) = run(0.0);
        let (lag_adaptive, still_adaptive) = run(9.0);
        assert!(lag_adaptive < 0.3 * lag_plain, "lag {lag_adaptive} vs {lag_plain}");
        assert_eq!(still_plain, still_adaptive);
    }
}
