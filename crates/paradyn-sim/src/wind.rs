//! Horizontal wind profile `w(h)`: a table of (height, speed) rows, optionally with the
//! meteorological direction each row blows from, linear between rows, constant beyond the
//! ends. Without directions (model 1) the wind blows toward +x (downrange); with them it is
//! turned into the track frame by the release heading ([`Wind::track`]).
use crate::error::{Error, Result};
use crate::model::limits;

/// The wind profile with a scale factor (1 as written; Monte Carlo studies scale it).
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    /// (height above ground m, speed m/s), heights strictly increasing in a validated model.
    pub points: Vec<(f64, f64)>,
    /// Multiplies every speed.
    pub scale: f64,
    /// The from-direction of every row (rad clockwise from true north), or `None` for a
    /// model-1 table (toward +x).
    pub directions: Option<Vec<f64>>,
    /// Added to every row's direction (rad; only with directions).
    pub direction_offset: f64,
}

impl Wind {
    /// A model-1 table (toward +x) with a scale factor.
    pub fn new(points: Vec<(f64, f64)>, scale: f64) -> Self {
        Self {
            points,
            scale,
            directions: None,
            direction_offset: 0.0,
        }
    }

    /// A table whose rows also give the direction the wind blows from (rad, true).
    pub fn with_directions(points: Vec<(f64, f64)>, directions: Vec<f64>) -> Self {
        Self {
            directions: Some(directions),
            ..Self::new(points, 1.0)
        }
    }

    /// True when the wind can blow across the track: a direction-form table that is not calm.
    pub fn has_crossrange(&self) -> bool {
        self.directions.is_some() && !self.is_calm()
    }

    /// The profile's components in the track frame of a release with true heading `heading`
    /// (rad): `w_x = −speed·cos(direction − ψ)`, `w_y = −speed·sin(direction − ψ)` for a
    /// direction-form table, `(speed, 0)` for a model-1 table; scaled by [`Wind::scale`].
    pub fn track(&self, heading: f64) -> TrackWind {
        let rows = self
            .points
            .iter()
            .enumerate()
            .map(|(i, &(h, speed))| {
                let v = self.scale * speed;
                match &self.directions {
                    None => (h, [v, 0.0]),
                    Some(d) => {
                        let rel = d[i] + self.direction_offset - heading;
                        (h, [-v * rel.cos(), -v * rel.sin()])
                    }
                }
            })
            .collect();
        TrackWind { rows }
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

    /// The band ([`Band`]) a piece starting at height `h` with vertical speed `vh` runs in,
    /// as `(w_x, 0)` (model 1's profile toward +x).
    pub fn band(&self, h: f64, vh: f64) -> Band {
        Band::of(&self.points, |&(z, w)| (z, [w, 0.0]), self.scale, h, vh)
    }

    /// Heights where `dw/dh` jumps (the table points), for the integrator's breakpoints.
    pub fn knots(&self) -> Vec<f64> {
        if self.points.len() < 2 {
            return vec![];
        }
        self.points.iter().map(|p| p.0).collect()
    }

    pub(crate) fn check(&self) -> Result<()> {
        self.check_directions()?;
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

impl Wind {
    fn check_directions(&self) -> Result<()> {
        let Some(d) = &self.directions else {
            if self.direction_offset != 0.0 {
                return Err(Error::invalid(
                    "wind.direction_offset",
                    "applies only to a wind table whose rows give a direction (this table's \
                     rows give a speed alone: the model-1 form, toward +x)",
                ));
            }
            return Ok(());
        };
        for (i, x) in d.iter().enumerate() {
            if !(x.is_finite() && x.abs() <= limits::ANGLE) {
                return Err(Error::invalid(
                    format!("wind[{i}].direction"),
                    format!("must lie within ±360 deg, found {} deg", x.to_degrees()),
                ));
            }
        }
        if !(self.direction_offset.is_finite() && self.direction_offset.abs() <= limits::ANGLE) {
            return Err(Error::invalid(
                "wind.direction_offset",
                format!(
                    "must lie within ±360 deg, found {} deg",
                    self.direction_offset.to_degrees()
                ),
            ));
        }
        Ok(())
    }
}

/// Heights within this distance of a table row (m) count as at the row: the flight's knot
/// tolerance (a knot crossing is landed on within 1 nm).
pub const AT_ROW: f64 = 1e-6;

/// One height band of a profile, frozen for a piece of the flight between two knot
/// crossings: `w(h) = scale·(w0 + slope·(h − h0))`, the same arithmetic as [`Wind::at`] and
/// [`TrackWind::at`] inside the band, continued linearly beyond its ends (where only trial
/// stages and root brackets reach). Evaluating one formula per piece keeps the right-hand
/// side smooth in it; with a lookup by height, a piece that starts on a row (a knot crossing
/// is landed on within 1 nm, on either side) could evaluate its first derivative with the
/// band it is leaving, an `O(h)` error its step's error estimate does not see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// A segment between two rows (else a constant: `scale·w0`, slope 0, as the lookup).
    linear: bool,
    h0: f64,
    w0: [f64; 2],
    slope: [f64; 2],
    scale: f64,
    /// `scale·slope`: the `dw/dh` returned.
    dwdh: [f64; 2],
}

impl Band {
    /// The band of the table `rows` (`row` gives a row's height and two components; values
    /// multiplied by `scale`) that a piece starting at height `h` with vertical speed `vh`
    /// runs in ([`band_index`]): constant below the first row and above the last, as the
    /// lookups are.
    fn of<T>(rows: &[T], row: impl Fn(&T) -> (f64, [f64; 2]), scale: f64, h: f64, vh: f64) -> Self {
        let n = rows.len();
        match n {
            0 => Self::constant([0.0; 2], scale),
            1 => Self::constant(row(&rows[0]).1, scale),
            _ => match band_index(rows, |r| row(r).0, h, vh) {
                0 => Self::constant(row(&rows[0]).1, scale),
                j if j >= n => Self::constant(row(&rows[n - 1]).1, scale),
                j => Self::segment(row(&rows[j - 1]), row(&rows[j]), scale),
            },
        }
    }

    fn constant(w: [f64; 2], scale: f64) -> Self {
        Self {
            linear: false,
            h0: 0.0,
            w0: [scale * w[0], scale * w[1]],
            slope: [0.0; 2],
            scale,
            dwdh: [0.0; 2],
        }
    }

    fn segment((h0, w0): (f64, [f64; 2]), (h1, w1): (f64, [f64; 2]), scale: f64) -> Self {
        let slope = [(w1[0] - w0[0]) / (h1 - h0), (w1[1] - w0[1]) / (h1 - h0)];
        Self {
            linear: true,
            h0,
            w0,
            slope,
            scale,
            dwdh: [scale * slope[0], scale * slope[1]],
        }
    }

    /// `(w_x, w_y)` and their height derivatives at `h`.
    #[inline(always)]
    pub fn at(&self, h: f64) -> ([f64; 2], [f64; 2]) {
        if !self.linear {
            return (self.w0, [0.0; 2]);
        }
        let d = h - self.h0;
        (
            [
                self.scale * (self.w0[0] + self.slope[0] * d),
                self.scale * (self.w0[1] + self.slope[1] * d),
            ],
            self.dwdh,
        )
    }
}

/// The band of a table with row heights `height(row)` in which a piece starting at height
/// `h` with vertical speed `vh` runs: `j` rows at or below `h` give band `j` (between rows
/// `j − 1` and `j`; 0 below the first row, `n` above the last), except that at a row (within
/// [`AT_ROW`]) the band on the side the store moves to is taken. Below the ground, the
/// band at the ground.
fn band_index<T>(rows: &[T], height: impl Fn(&T) -> f64, h: f64, vh: f64) -> usize {
    let h = h.max(0.0);
    let n = rows.len();
    let mut j = rows.partition_point(|r| height(r) <= h);
    if j >= 1 && h - height(&rows[j - 1]) < AT_ROW && vh < 0.0 {
        j -= 1;
    } else if j < n && height(&rows[j]) - h < AT_ROW && vh > 0.0 {
        j += 1;
    }
    j
}

/// The wind in the track frame, `w(h) = (w_x, w_y)`: linear between rows, constant beyond.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackWind {
    /// (height m, [w_x, w_y] m/s), heights strictly increasing.
    rows: Vec<(f64, [f64; 2])>,
}

impl TrackWind {
    /// The band ([`Band`]) a piece starting at height `h` with vertical speed `vh` runs in.
    pub fn band(&self, h: f64, vh: f64) -> Band {
        Band::of(&self.rows, |&row| row, 1.0, h, vh)
    }

    /// `(w_x, w_y)` and `(dw_x/dh, dw_y/dh)` at `h`; below the ground continued with the
    /// value and slope at the ground, as [`Wind::at`] does.
    #[inline]
    pub fn at(&self, h: f64) -> ([f64; 2], [f64; 2]) {
        if h < 0.0 {
            let (w0, s0) = self.at(0.0);
            return ([w0[0] + s0[0] * h, w0[1] + s0[1] * h], s0);
        }
        let p = &self.rows;
        let n = p.len();
        if n == 0 {
            return ([0.0; 2], [0.0; 2]);
        }
        if n == 1 || h < p[0].0 {
            return (p[0].1, [0.0; 2]);
        }
        if h >= p[n - 1].0 {
            return (p[n - 1].1, [0.0; 2]);
        }
        let i = p.partition_point(|q| q.0 <= h).saturating_sub(1).min(n - 2);
        let ((h0, w0), (h1, w1)) = (p[i], p[i + 1]);
        let s = [(w1[0] - w0[0]) / (h1 - h0), (w1[1] - w0[1]) / (h1 - h0)];
        ([w0[0] + s[0] * (h - h0), w0[1] + s[1] * (h - h0)], s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A piece's band gives the table lookup's numbers, bit for bit, at every height of the
    /// segment it was made in (away from a row), whichever way the store moves; at a row it is
    /// the band the store moves into.
    #[test]
    fn a_band_agrees_with_the_lookup_and_takes_the_side_of_motion_at_a_row() {
        let points = vec![
            (-20.0, 0.0),
            (0.0, 1.5),
            (300.0, 2.0),
            (1000.0, -0.0),
            (1200.0, 7.25),
        ];
        let rows: Vec<f64> = points.iter().map(|p| p.0).collect();
        let model1 = Wind::new(points.clone(), 1.3);
        let turning = Wind::with_directions(points, vec![0.1, 1.0, 2.5, 4.0, 5.5]).track(0.7);
        // The segment index of the lookup's tie-up rule.
        let seg = |h: f64| rows.partition_point(|&r| r <= h);
        let heights: Vec<f64> = (0..1500).map(|i| f64::from(i) * 0.97).collect();
        for &start in &heights {
            if rows.iter().any(|&r| (r - start).abs() < AT_ROW) {
                continue;
            }
            for vh in [-1.0, 1.0] {
                let (b1, b3) = (model1.band(start, vh), turning.band(start, vh));
                for &h in heights.iter().filter(|&&h| seg(h) == seg(start)) {
                    let ((w, s), (w_ref, s_ref)) = (b1.at(h), model1.at(h));
                    assert_eq!(
                        (w[0].to_bits(), s[0].to_bits()),
                        (w_ref.to_bits(), s_ref.to_bits()),
                        "h {h} from {start}"
                    );
                    assert_eq!(
                        format!("{:?}", b3.at(h)),
                        format!("{:?}", turning.at(h)),
                        "h {h} from {start}"
                    );
                }
            }
        }
        // On the row at 300 m (and within AT_ROW of it): descending, the band below
        // (0–300 m), ascending the band above (300–1000 m).
        let planar = |b: Band, h: f64| {
            let (w, s) = b.at(h);
            (w[0], s[0])
        };
        for start in [300.0, 300.0 - 0.5e-6, 300.0 + 0.5e-6] {
            let (down, up) = (model1.band(start, -5.0), model1.band(start, 5.0));
            assert_eq!(planar(down, 150.0), model1.at(150.0), "from {start}");
            assert_eq!(planar(up, 650.0), model1.at(650.0), "from {start}");
            assert_ne!(planar(down, 650.0), model1.at(650.0));
        }
        // Away from the row the side of motion does not matter.
        assert_eq!(model1.band(299.0, 5.0), model1.band(299.0, -5.0));
    }

    #[test]
    fn direction_form_turns_into_the_track_frame() {
        // Heading 90° (east). A wind from the north (0°) blows toward the south: to the
        // right of an eastbound track, so w_y = +speed; from the east (90°) it is a headwind.
        let d = std::f64::consts::FRAC_PI_2;
        let w = Wind::with_directions(vec![(0.0, 10.0), (100.0, 20.0)], vec![0.0, d]);
        let t = w.track(d);
        let (w0, _) = t.at(0.0);
        assert!(
            (w0[0] - 0.0).abs() < 1e-12 && (w0[1] - 10.0).abs() < 1e-12,
            "{w0:?}"
        );
        let (w1, _) = t.at(100.0);
        assert!((w1[0] + 20.0).abs() < 1e-12 && w1[1].abs() < 1e-12, "{w1:?}");
        // Halfway the components are interpolated (not speed and direction).
        let (wm, s) = t.at(50.0);
        assert!(
            (wm[0] + 10.0).abs() < 1e-12 && (wm[1] - 5.0).abs() < 1e-12,
            "{wm:?}"
        );
        assert!((s[0] + 0.2).abs() < 1e-15 && (s[1] + 0.1).abs() < 1e-15, "{s:?}");
        // A model-1 table is (speed, 0) whatever the heading.
        let m1 = Wind::new(vec![(0.0, 3.0)], 2.0).track(1.0);
        assert_eq!(m1.at(10.0), ([6.0, 0.0], [0.0, 0.0]));
    }

    #[test]
    fn a_direction_offset_on_a_model_1_table_is_an_error() {
        let mut w = Wind::new(vec![(0.0, 3.0)], 1.0);
        w.direction_offset = 0.1;
        let e = w.check().unwrap_err().to_string();
        assert!(e.contains("wind.direction_offset"), "{e}");
    }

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
