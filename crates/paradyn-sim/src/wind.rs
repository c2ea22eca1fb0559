//! Horizontal wind profile `w(h)`: a table of (height, speed), linear between points,
//! constant beyond its ends, positive downrange (+x).
use crate::error::{Error, Result};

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
                // Few points: a linear scan beats a binary search.
                let mut i = 0;
                while i + 2 < n && h >= p[i + 1].0 {
                    i += 1;
                }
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
        if !self.scale.is_finite() {
            return Err(Error::invalid("wind.scale", "not finite"));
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
}
