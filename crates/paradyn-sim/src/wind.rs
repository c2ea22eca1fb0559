//! Horizontal wind profile `w(h)`: a table of (height, speed), linear between points,
//! constant beyond its ends, positive downrange (+x).
use crate::error::{Error, Result};
use crate::model::limits;

/// The wind profile with a scale factor (1 as written; Monte Carlo studies scale it).
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    /// (height above ground m, speed m/s), heights strictly increasing after [`Wind::check`].
    pub points: Vec<(f64, f64)>,
    /// Multiplies every speed.
    pub scale: f64,
}

impl Wind {
    pub fn new(points: Vec<(f64, f64)>, scale: f64) -> Self {
        Self { points, scale }
    }

    /// No wind at all.
    pub fn is_calm(&self) -> bool {
        self.points.is_empty() || self.scale == 0.0 || self.points.iter().all(|p| p.1 == 0.0)
    }

    /// Speed `w(h)` (m/s) and slope `dw/dh` (1/s). At a table point the slope of the
    /// segment above is taken (the integrator stops there anyway).
    ///
    /// Below the ground (`h < 0`, never flown: only the integrator's trial stages of the
    /// step that crosses the ground go there) the profile continues with its value and slope
    /// at the ground, so a table point at 0 m puts no kink inside that step.
    #[inline]
    pub fn at(&self, h: f64) -> (f64, f64) {
        if h < 0.0 {
            let (w0, s0) = self.at(0.0);
            return (w0 + s0 * h, s0);
        }
        let p = &self.points;
        match p.len() {
            0 => (0.0, 0.0),
            1 => (self.scale * p[0].1, 0.0),
            n => {
                if h < p[0].0 {
                    return (self.scale * p[0].1, 0.0);
                }
                if h >= p[n - 1].0 {
                    return (self.scale * p[n - 1].1, 0.0);
                }
                // The segment [p[i], p[i+1]] holding h: binary search, O(log n) (the table
                // may have up to 10 000 rows). p[0].0 <= h < p[n-1].0 here, so 0 <= i <= n-2.
                let i = p.partition_point(|q| q.0 <= h).saturating_sub(1).min(n - 2);
                let (h0, w0) = p[i];
                let (h1, w1) = p[i + 1];
                let slope = (w1 - w0) / (h1 - h0);
                (self.scale * (w0 + slope * (h - h0)), self.scale * slope)
            }
        }
    }

    /// Heights where `dw/dh` jumps (the table points), for the integrator's breakpoints.
    pub fn knots(&self) -> Vec<f64> {
        if self.points.len() < 2 {
            return vec![];
        }
        self.points.iter().map(|p| p.0).collect()
    }

    pub(crate) fn check(&self) -> Result<()> {
        for (i, w) in self.points.windows(2).enumerate() {
            if w[1].0 <= w[0].0 {
                return Err(Error::invalid(
                    format!("wind[{}].height", i + 1),
                    format!(
                        "wind heights must increase strictly: {} m follows {} m",
                        w[1].0, w[0].0
                    ),
                ));
            }
        }
        if !(self.scale.is_finite() && self.scale.abs() <= limits::COEFFICIENT) {
            return Err(Error::invalid(
                "wind.scale",
                format!(
                    "must be finite and within ±{:e} (the documented input limit), found {}",
                    limits::COEFFICIENT,
                    self.scale
                ),
            ));
        }
        for (i, &(h, w)) in self.points.iter().enumerate() {
            if !(h.is_finite() && h.abs() <= limits::HEIGHT) {
                return Err(Error::invalid(
                    format!("wind[{i}].height"),
                    format!("must lie within ±{} m, found {h} m", limits::HEIGHT),
                ));
            }
            if !(w.is_finite() && w.abs() <= limits::SPEED) {
                return Err(Error::invalid(
                    format!("wind[{i}].speed"),
                    format!("must lie within ±{} m/s, found {w} m/s", limits::SPEED),
                ));
            }
            if !(w * self.scale).is_finite() || (w * self.scale).abs() > limits::SPEED {
                return Err(Error::invalid(
                    "wind.scale",
                    format!(
                        "scales wind[{i}].speed to {} m/s, beyond ±{} m/s",
                        w * self.scale,
                        limits::SPEED
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_ends() {
        let w = Wind::new(vec![(0.0, 2.0), (300.0, 8.0), (1000.0, 8.0)], 1.0);
        // Below ground: continued with the slope at the ground (0.02 /s here).
        assert_eq!(w.at(0.0), (2.0, 0.02));
        assert_eq!(w.at(-5.0), (2.0 - 0.1, 0.02));
        assert_eq!(w.at(150.0), (5.0, 0.02));
        assert_eq!(w.at(600.0), (8.0, 0.0));
        assert_eq!(w.at(5000.0), (8.0, 0.0));
        let w2 = Wind::new(w.points.clone(), 0.5);
        assert_eq!(w2.at(150.0), (2.5, 0.01));
        // A table above the ground is constant below its first point.
        let w3 = Wind::new(vec![(50.0, 4.0), (300.0, 8.0)], 1.0);
        assert_eq!(w3.at(10.0), (4.0, 0.0));
        assert_eq!(w3.at(-1.0), (4.0, 0.0));
    }

    #[test]
    fn binary_search_matches_a_linear_scan_on_a_large_table() {
        // 10 000 rows (the input limit), uneven spacing; the segment is found by a linear
        // scan here, written independently of `at`.
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let x = f64::from(i);
                (x * 1.5 + (x * 0.37).sin(), (x * 0.01).cos() * 10.0)
            })
            .collect();
        let w = Wind::new(pts.clone(), 1.0);
        for k in 0..3000 {
            let h = f64::from(k) * 5.0 + 0.123;
            let seg = (0..pts.len() - 1)
                .find(|&i| pts[i].0 <= h && h < pts[i + 1].0)
                .unwrap_or(pts.len() - 2);
            let (h0, w0) = pts[seg];
            let (h1, w1) = pts[seg + 1];
            let expect = if h >= pts[pts.len() - 1].0 {
                (w1, 0.0)
            } else {
                let s = (w1 - w0) / (h1 - h0);
                (w0 + s * (h - h0), s)
            };
            assert_eq!(w.at(h), expect, "h = {h}");
        }
        // At a table point, the segment above.
        let (h5, _) = pts[5];
        assert_eq!(w.at(h5).1, (pts[6].1 - pts[5].1) / (pts[6].0 - pts[5].0));
    }
}
