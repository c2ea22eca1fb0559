//! Air density: the 1976 standard atmosphere (troposphere and the isothermal layer to 20 km)
//! with a ground elevation and a temperature offset, or a constant density.
use crate::error::{Error, Result};
use crate::model::G;

/// Sea-level standard temperature (K).
pub const T0: f64 = 288.15;
/// Sea-level standard pressure (Pa).
pub const P0: f64 = 101_325.0;
/// Tropospheric lapse rate (K/m).
pub const LAPSE: f64 = 0.0065;
/// Specific gas constant of air (J/(kg K)).
pub const R_AIR: f64 = 287.052_87;
/// Tropopause altitude (m above sea level).
pub const Z_TROPOPAUSE: f64 = 11_000.0;
/// Top of the modelled atmosphere (m above sea level).
pub const Z_TOP: f64 = 20_000.0;

/// How the air density `ρ` and `dρ/dh` vary with height above ground (docs/model.md,
/// *Atmosphere and wind*).
#[derive(Debug, Clone, PartialEq)]
pub enum Atmosphere {
    /// ISA 1976; `z = h + ground_elevation`; `ρ = p_std(z) / (R (T_std(z) + ΔT))`.
    Isa {
        /// Ground elevation above sea level (m).
        ground_elevation: f64,
        /// Temperature offset ΔT (K).
        temperature_offset: f64,
    },
    /// The same density everywhere, `dρ/dh = 0` (the paper non-dimensionalises with the
    /// density at launch; docs/model.md, *Atmosphere and wind*).
    Constant {
        /// ρ (kg/m³).
        density: f64,
    },
}

impl Atmosphere {
    /// The ISA with a ground elevation (m) and a temperature offset (K).
    pub fn isa(ground_elevation: f64, temperature_offset: f64) -> Self {
        Self::Isa {
            ground_elevation,
            temperature_offset,
        }
    }

    /// Density (kg/m³) and its height derivative dρ/dh (kg/m⁴) at height `h` above ground.
    /// `None` above the model's top.
    #[inline]
    pub fn density(&self, h: f64) -> Option<(f64, f64)> {
        self.air().density(h)
    }

    /// The atmosphere resolved for repeated evaluation ([`Air`]): for the ISA, the pressure
    /// table's reference is taken here, once, not at every [`Air::density`].
    #[inline]
    pub(crate) fn air(&self) -> Air {
        match *self {
            Self::Constant { density } => Air::Constant { density },
            Self::Isa {
                ground_elevation,
                temperature_offset,
            } => Air::Isa {
                ground_elevation,
                temperature_offset,
                table: pressure_table(),
            },
        }
    }

    /// Heights above ground where the density law changes form (the tropopause).
    pub fn kinks(&self) -> Vec<f64> {
        match *self {
            Self::Isa { ground_elevation, .. } => vec![Z_TROPOPAUSE - ground_elevation],
            Self::Constant { .. } => vec![],
        }
    }

    /// The highest release height above ground the model accepts (m): the ISA's top (20 km
    /// above sea level) minus the ground elevation; for a constant density the input limit.
    pub fn max_release_height(&self) -> f64 {
        match *self {
            Self::Isa { ground_elevation, .. } => Z_TOP - ground_elevation,
            Self::Constant { .. } => crate::model::limits::HEIGHT,
        }
    }

    /// Elevation of the ground above sea level (m).
    pub fn ground_elevation(&self) -> f64 {
        match *self {
            Self::Isa { ground_elevation, .. } => ground_elevation,
            Self::Constant { .. } => 0.0,
        }
    }

    pub(crate) fn check(&self, release_height: f64) -> Result<()> {
        match *self {
            Self::Constant { density } => {
                if release_height > crate::model::limits::HEIGHT {
                    return Err(Error::invalid(
                        "release.altitude",
                        format!(
                            "must lie within {} m, found {release_height} m",
                            crate::model::limits::HEIGHT
                        ),
                    ));
                }
                if density > 0.0 && density <= crate::model::limits::DENSITY {
                    Ok(())
                } else if density > 0.0 {
                    Err(Error::invalid(
                        "atmosphere.density",
                        format!(
                            "the density must be at most {} kg/m3 (the documented input limit), found {density}",
                            crate::model::limits::DENSITY
                        ),
                    ))
                } else {
                    Err(Error::invalid(
                        "atmosphere.density",
                        format!("the density must be positive, found {density}"),
                    ))
                }
            }
            Self::Isa {
                ground_elevation,
                temperature_offset,
                ..
            } => {
                if !(-500.0..=Z_TOP).contains(&ground_elevation) {
                    return Err(Error::invalid(
                        "atmosphere.ground_elevation",
                        format!("must lie between -500 m and 20 km, found {ground_elevation} m"),
                    ));
                }
                if !(-100.0..=100.0).contains(&temperature_offset) {
                    return Err(Error::invalid(
                        "atmosphere.temperature_offset",
                        format!("must lie within ±100 K, found {temperature_offset} K"),
                    ));
                }
                if release_height + ground_elevation > Z_TOP {
                    return Err(Error::invalid(
                        "release.altitude",
                        format!(
                            "release at {} m above sea level is above the ISA model's top (20 km)",
                            release_height + ground_elevation
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// An [`Atmosphere`] resolved for the right-hand side (built once per piece): the same
/// density law, with the ISA's pressure table at hand (no `OnceLock` access per evaluation).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Air {
    Isa {
        ground_elevation: f64,
        temperature_offset: f64,
        table: &'static PressureTable,
    },
    Constant {
        density: f64,
    },
}

impl Air {
    /// [`Atmosphere::density`]: density (kg/m³) and dρ/dh (kg/m⁴) at height `h` above
    /// ground, `None` above the model's top.
    #[inline(always)]
    pub(crate) fn density(&self, h: f64) -> Option<(f64, f64)> {
        match *self {
            Self::Constant { density } => Some((density, 0.0)),
            Self::Isa {
                ground_elevation,
                temperature_offset,
                table,
            } => {
                let z = h + ground_elevation;
                if z > Z_TOP {
                    return None;
                }
                let p = pressure_in(table, z);
                Some(isa_density(z, temperature_offset, p))
            }
        }
    }

    /// [`Air::density`] where it is the interpolated pressure table's (the ISA between
    /// −1000 m and 20 km above sea level, which lies below the top) or constant; `None`
    /// elsewhere — above the top, below the table, not a number — where the caller takes
    /// [`Air::density`]'s way. The same numbers as [`Air::density`] where `Some`, with
    /// neither the top's comparison (the table's range implies it) nor a call on the way
    /// (the closed form's `powf`, `exp`): the right-hand side's hot path
    /// (`flight::stage`).
    #[inline(always)]
    pub(crate) fn density_tabled(&self, h: f64) -> Option<(f64, f64)> {
        match *self {
            Self::Constant { density } => Some((density, 0.0)),
            Self::Isa {
                ground_elevation,
                temperature_offset,
                table,
            } => {
                let z = h + ground_elevation;
                let p = table_pressure(table, z)?;
                Some(isa_density(z, temperature_offset, p))
            }
        }
    }
}

/// The ISA's `ρ` and `dρ/dh` at `z` m above sea level with temperature offset `dt` and the
/// standard pressure `p` there.
#[inline(always)]
fn isa_density(z: f64, dt: f64, p: f64) -> (f64, f64) {
    // `T0 − L·min(z, 11 km)`: above the tropopause the same operations on its height as
    // `T0 − L·Z_TROPOPAUSE`.
    let t_std = T0 - LAPSE * z.min(Z_TROPOPAUSE);
    let lapse = if z <= Z_TROPOPAUSE { LAPSE } else { 0.0 };
    let inv_t = 1.0 / (t_std + dt);
    let rho = p * inv_t * (1.0 / R_AIR);
    // dp/dz = −g p/(R T_std) (standard pressure law); dT/dz = −L below 11 km.
    let drho = rho * (lapse * inv_t - (G / R_AIR) / t_std);
    (rho, drho)
}

/// The standard pressure law in closed form (Pa) at `z` m above sea level: troposphere
/// `p0 (T_std/T0)^(g/(R L))`, isothermal layer `p11 exp(−g (z − 11 km)/(R T11))`.
#[cold]
pub fn standard_pressure_exact(z: f64) -> f64 {
    let expo = G / (R_AIR * LAPSE);
    if z <= Z_TROPOPAUSE {
        P0 * ((T0 - LAPSE * z) / T0).powf(expo)
    } else {
        let t11 = T0 - LAPSE * Z_TROPOPAUSE;
        let p11 = P0 * (t11 / T0).powf(expo);
        p11 * (-G * (z - Z_TROPOPAUSE) / (R_AIR * t11)).exp()
    }
}

/// Lowest height of the pressure table (m above sea level); below it the closed form is used.
const TABLE_Z0: f64 = -1000.0;
/// Knot spacing of the pressure table (m).
const TABLE_DZ: f64 = 10.0;
const TABLE_N: usize = ((Z_TOP - TABLE_Z0) / TABLE_DZ) as usize + 1;

/// Per 10 m interval, the cubic `p(u) = c0 + u (c1 + u (c2 + u c3))`, `u ∈ [0, 1)`, that
/// interpolates the exact pressure and its slope at both ends (cubic Hermite).
pub(crate) type PressureTable = [[f64; 4]; TABLE_N - 1];

/// The [`PressureTable`], computed once from the closed form.
fn pressure_table() -> &'static PressureTable {
    static TABLE: std::sync::OnceLock<Box<PressureTable>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let knot = |i: usize| {
            let z = TABLE_Z0 + TABLE_DZ * i as f64;
            let p = standard_pressure_exact(z);
            let t_std = if z <= Z_TROPOPAUSE {
                T0 - LAPSE * z
            } else {
                T0 - LAPSE * Z_TROPOPAUSE
            };
            // Slope per unit of u (one interval): dp/dz · Δz, dp/dz = −g p/(R T_std).
            (p, -G * p / (R_AIR * t_std) * TABLE_DZ)
        };
        let rows: Box<[[f64; 4]]> = (0..TABLE_N - 1)
            .map(|i| {
                let ((p0, d0), (p1, d1)) = (knot(i), knot(i + 1));
                [p0, d0, 3.0 * (p1 - p0) - 2.0 * d0 - d1, 2.0 * (p0 - p1) + d0 + d1]
            })
            .collect();
        rows.try_into().expect("one row per interval")
    })
}

/// The standard pressure (Pa) at `z` m above sea level.
///
/// The simulator's hot path: a cubic Hermite interpolation of exact values and slopes at
/// 10 m knots (the tropopause is a knot, so each piece is smooth), stored as polynomial
/// coefficients. Its relative error is below 1e-13 (tested against
/// [`standard_pressure_exact`]): the same numbers as the closed form for every purpose here,
/// at a fraction of the cost of `powf`.
#[inline]
pub fn standard_pressure(z: f64) -> f64 {
    pressure_in(pressure_table(), z)
}

/// [`standard_pressure`] with the table at hand.
#[inline(always)]
fn pressure_in(table: &PressureTable, z: f64) -> f64 {
    match table_pressure(table, z) {
        Some(p) => p,
        None => standard_pressure_exact(z),
    }
}

/// The table's pressure at `z` (m above sea level) where it covers `z`, `[−1000 m, 20 km)`;
/// `None` elsewhere and for NaN.
#[inline(always)]
fn table_pressure(table: &PressureTable, z: f64) -> Option<f64> {
    let s = (z - TABLE_Z0) * (1.0 / TABLE_DZ);
    // `s ∈ [0, TABLE_N − 1)` exactly when its (saturating) truncation `i` indexes the table
    // and `u = s − i ≥ 0` (`s ∈ (−1, 0)` truncates to 0 with `u < 0`; NaN gives `u` NaN):
    // one float comparison, not two. i32 converts cheaply, both ways. `z ≥ 20 km` gives
    // `s ≥ TABLE_N − 1` (both roundings are monotone and exact at the last knot).
    let i = s as i32;
    let u = s - f64::from(i);
    match table.get(i as usize) {
        Some(&[c0, c1, c2, c3]) if u >= 0.0 => Some(c0 + u * (c1 + u * (c2 + u * c3))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_table_matches_closed_form() {
        let mut worst: f64 = 0.0;
        let mut z = -1500.0;
        while z <= Z_TOP {
            let rel = (standard_pressure(z) / standard_pressure_exact(z) - 1.0).abs();
            worst = worst.max(rel);
            z += 0.37;
        }
        assert!(worst < 1e-13, "worst relative error {worst:e}");
    }

    #[test]
    fn outside_the_table_the_closed_form_is_used() {
        // Just below the table's first knot (where the index truncates to 0), beyond its last
        // interval, and not a number.
        for z in [-1000.5, -1009.9, -1000.0 - 1e-9, 20_000.0, 20_000.5, 25_000.0] {
            assert_eq!(standard_pressure(z), standard_pressure_exact(z), "z = {z}");
        }
        assert!(standard_pressure(f64::NAN).is_nan());
        // The first knot itself is in the table.
        let first = pressure_table()[0][0];
        assert_eq!(standard_pressure(-1000.0), first);
    }

    #[test]
    fn tabled_density_is_the_density_where_given() {
        for atm in [
            Atmosphere::isa(0.0, 0.0),
            Atmosphere::isa(-400.0, -20.0),
            Atmosphere::isa(1200.0, 15.0),
            Atmosphere::Constant { density: 1.1 },
        ] {
            let air = atm.air();
            let ge = atm.ground_elevation();
            let isa = matches!(atm, Atmosphere::Isa { .. });
            let mut h = -700.0;
            while h <= Z_TOP + 50.0 {
                match air.density_tabled(h) {
                    Some(d) => assert_eq!(Some(d), air.density(h), "h = {h}"),
                    None => assert!(isa && !(-1000.0..Z_TOP).contains(&(h + ge)), "h = {h}"),
                }
                h += 0.731;
            }
            // The top itself is the closed form's, above it there is no air.
            let top = atm.max_release_height();
            if isa {
                assert_eq!(air.density_tabled(top), None);
                assert!(air.density(top).is_some());
                assert_eq!(air.density_tabled(top + 1e-9), None);
                assert!(air.density_tabled(top - 1e-3).is_some());
            }
            assert_eq!(air.density_tabled(f64::NAN).is_some(), !isa);
        }
    }

    #[test]
    fn isa_table_values() {
        // Standard atmosphere tables: ρ(0) = 1.225 kg/m³, ρ(1000 m) = 1.1117, ρ(11 km) = 0.36392,
        // ρ(20 km) = 0.088035.
        let a = Atmosphere::isa(0.0, 0.0);
        let rho = |h: f64| a.density(h).unwrap().0;
        assert!((rho(0.0) - 1.2250).abs() < 1e-4);
        assert!((rho(1000.0) - 1.1117).abs() < 1e-4);
        assert!((rho(11_000.0) - 0.36392).abs() < 1e-4);
        assert!((rho(20_000.0) - 0.088_035).abs() < 1e-5);
        assert!(a.density(20_001.0).is_none());
    }

    #[test]
    fn ground_elevation_and_offset() {
        let a = Atmosphere::isa(1200.0, 15.0);
        let (rho, _) = a.density(0.0).unwrap();
        let t_std = T0 - LAPSE * 1200.0;
        let p = P0 * (t_std / T0).powf(G / (R_AIR * LAPSE));
        assert!((rho - p / (R_AIR * (t_std + 15.0))).abs() < 1e-14);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let a = Atmosphere::isa(300.0, -10.0);
        for &h in &[0.0, 500.0, 5000.0, 12_000.0, 15_000.0] {
            let d = 1e-3;
            let fd = (a.density(h + d).unwrap().0 - a.density(h - d).unwrap().0) / (2.0 * d);
            let an = a.density(h).unwrap().1;
            assert!(
                (fd - an).abs() < 1e-9 * a.density(h).unwrap().0.max(1.0),
                "h={h}: {fd} vs {an}"
            );
        }
    }
}
