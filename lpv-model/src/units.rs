//! Physical quantities in design files: SI numbers, or strings with a unit.
//!
//! A design file may write a quantity as a bare number, taken in SI units
//! (rad, rad/s, N·m, s, m/s²), or as a string `"<number> <unit>"`, e.g.
//! `"-75 deg"`, `"3 rad/s"`, `"6 N*m"`, `"10 ms"`. The space is optional
//! (`"10ms"`). A unit of the wrong kind for the key (`"6 N*m"` where an angle
//! is expected) is an error that names both the unit and the expected kind.

use std::fmt;

/// The physical dimension a design-file key expects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    /// A plain number; `%` is accepted (`"2 %"` = 0.02).
    Dimensionless,
    /// An angle, SI unit rad; also `deg`, `°`, `mrad`, `urad`.
    Angle,
    /// An angular velocity, SI unit rad/s; also `deg/s`, `rpm`, `mrad/s`.
    AngularVelocity,
    /// A torque, SI unit N·m; also written `N*m`, `Nm`, `N m`, `mN*m`.
    Torque,
    /// A duration, SI unit s; also `ms`, `us`, `µs`, `min`.
    Time,
    /// An acceleration, SI unit m/s²; also written `m/s^2`.
    Acceleration,
    /// An angular acceleration, SI unit rad/s²; also `deg/s^2` (the input
    /// `v` of an inertia-normalised design, `[model] input`).
    AngularAcceleration,
    /// A rotational stiffness (proportional gain), SI unit N·m/rad.
    Stiffness,
    /// A rotational damping (derivative gain), SI unit N·m·s/rad.
    Damping,
    /// A frequency, SI unit Hz (cycles per second); also `kHz`, `mHz`. A
    /// bandwidth `f` in Hz is the angular frequency `ω = 2π f` rad/s.
    Frequency,
}

impl Dimension {
    /// A short human name with the accepted units, for error messages.
    pub fn describe(self) -> &'static str {
        match self {
            Dimension::Dimensionless => "a plain number (or a percentage, `%`)",
            Dimension::Angle => "an angle (rad, deg, mrad)",
            Dimension::AngularVelocity => "an angular velocity (rad/s, deg/s, rpm)",
            Dimension::Torque => "a torque (N*m, mN*m)",
            Dimension::Time => "a duration (s, ms, us)",
            Dimension::Acceleration => "an acceleration (m/s^2)",
            Dimension::AngularAcceleration => "an angular acceleration (rad/s^2, deg/s^2)",
            Dimension::Stiffness => "a stiffness (N*m/rad)",
            Dimension::Damping => "a damping (N*m*s/rad)",
            Dimension::Frequency => "a frequency (Hz, kHz, mHz)",
        }
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

/// Why a quantity string could not be read (the caller adds file and key).
#[derive(Debug, Clone, PartialEq)]
pub enum UnitError {
    /// The string does not start with a number.
    BadNumber(String),
    /// The unit is not known at all.
    UnknownUnit(String),
    /// The unit is known but of another dimension than the key expects.
    WrongDimension {
        /// The unit as written.
        unit: String,
        /// The dimension of that unit.
        found: Dimension,
        /// The dimension the key expects.
        expected: Dimension,
    },
    /// The number is NaN or infinite.
    NotFinite(String),
}

impl fmt::Display for UnitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnitError::BadNumber(s) => write!(f, "`{s}` does not start with a number"),
            UnitError::UnknownUnit(u) => write!(f, "unknown unit `{u}`"),
            UnitError::WrongDimension {
                unit,
                found,
                expected,
            } => write!(
                f,
                "unit `{unit}` is {found}, but this key expects {expected}"
            ),
            UnitError::NotFinite(s) => write!(f, "`{s}` is not a finite number"),
        }
    }
}

/// Table of accepted units: (spelling after normalisation, dimension, factor to SI).
const UNITS: &[(&str, Dimension, f64)] = &[
    ("%", Dimension::Dimensionless, 0.01),
    ("rad", Dimension::Angle, 1.0),
    ("mrad", Dimension::Angle, 1e-3),
    ("urad", Dimension::Angle, 1e-6),
    ("µrad", Dimension::Angle, 1e-6),
    ("deg", Dimension::Angle, std::f64::consts::PI / 180.0),
    ("°", Dimension::Angle, std::f64::consts::PI / 180.0),
    ("rad/s", Dimension::AngularVelocity, 1.0),
    ("mrad/s", Dimension::AngularVelocity, 1e-3),
    (
        "deg/s",
        Dimension::AngularVelocity,
        std::f64::consts::PI / 180.0,
    ),
    (
        "°/s",
        Dimension::AngularVelocity,
        std::f64::consts::PI / 180.0,
    ),
    (
        "rpm",
        Dimension::AngularVelocity,
        std::f64::consts::PI / 30.0,
    ),
    ("N*m", Dimension::Torque, 1.0),
    ("Nm", Dimension::Torque, 1.0),
    ("mN*m", Dimension::Torque, 1e-3),
    ("mNm", Dimension::Torque, 1e-3),
    ("s", Dimension::Time, 1.0),
    ("ms", Dimension::Time, 1e-3),
    ("us", Dimension::Time, 1e-6),
    ("µs", Dimension::Time, 1e-6),
    ("min", Dimension::Time, 60.0),
    ("m/s^2", Dimension::Acceleration, 1.0),
    ("rad/s^2", Dimension::AngularAcceleration, 1.0),
    (
        "deg/s^2",
        Dimension::AngularAcceleration,
        std::f64::consts::PI / 180.0,
    ),
    ("N*m/rad", Dimension::Stiffness, 1.0),
    ("Nm/rad", Dimension::Stiffness, 1.0),
    ("N*m*s/rad", Dimension::Damping, 1.0),
    ("Nms/rad", Dimension::Damping, 1.0),
    ("Hz", Dimension::Frequency, 1.0),
    ("kHz", Dimension::Frequency, 1e3),
    ("mHz", Dimension::Frequency, 1e-3),
];

/// Normalises a unit spelling: `·`/`⋅`/space between factors become `*`,
/// `²` becomes `^2`, surrounding blanks go.
fn normalise_unit(u: &str) -> String {
    let u = u.trim();
    let mut out = String::with_capacity(u.len());
    let mut pending_space = false;
    for c in u.chars() {
        match c {
            ' ' | '\t' => pending_space = true,
            '·' | '⋅' => {
                out.push('*');
                pending_space = false;
            }
            '²' => {
                out.push_str("^2");
                pending_space = false;
            }
            _ => {
                if pending_space
                    && !out.ends_with('*')
                    && !out.ends_with('/')
                    && c != '*'
                    && c != '/'
                {
                    out.push('*');
                }
                pending_space = false;
                out.push(c);
            }
        }
    }
    out
}

/// Splits `"-75 deg"` into its number and unit; the unit may be empty.
fn split_number(s: &str) -> Result<(f64, &str), UnitError> {
    let t = s.trim();
    let b = t.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    if !b.get(i).is_some_and(|c| c.is_ascii_digit() || *c == b'.') {
        return Err(UnitError::BadNumber(s.to_string()));
    }
    // The exponent only if followed by digits (so a unit may not start with `e`).
    let i = lpv_expr::number_end(|k| b.get(k).map(|c| char::from(*c)), i);
    let num: f64 = t[..i]
        .parse()
        .map_err(|_| UnitError::BadNumber(s.to_string()))?;
    Ok((num, &t[i..]))
}

/// Reads a quantity string and converts it to SI for the expected dimension.
///
/// An empty unit means SI. `"2 %"` is accepted only for dimensionless keys.
pub fn parse_quantity(s: &str, expected: Dimension) -> Result<f64, UnitError> {
    let (num, unit) = split_number(s)?;
    let unit = normalise_unit(unit);
    let value = if unit.is_empty() {
        num
    } else {
        let Some(&(_, dim, factor)) = UNITS.iter().find(|(name, _, _)| *name == unit) else {
            return Err(UnitError::UnknownUnit(unit));
        };
        if dim != expected {
            return Err(UnitError::WrongDimension {
                unit,
                found: dim,
                expected,
            });
        }
        num * factor
    };
    if !value.is_finite() {
        return Err(UnitError::NotFinite(s.to_string()));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_units() {
        let d = |s| parse_quantity(s, Dimension::Angle).unwrap();
        assert!((d("-75 deg") + 75.0_f64.to_radians()).abs() < 1e-15);
        assert!((d("1.5") - 1.5).abs() < 1e-15);
        assert!((d("1e-4 rad") - 1e-4).abs() < 1e-20);
        assert!((d("45°") - 45.0_f64.to_radians()).abs() < 1e-15);
        assert_eq!(parse_quantity("6 N*m", Dimension::Torque), Ok(6.0));
        assert_eq!(parse_quantity("6 N·m", Dimension::Torque), Ok(6.0));
        assert_eq!(parse_quantity("6 N m", Dimension::Torque), Ok(6.0));
        assert_eq!(parse_quantity("10 ms", Dimension::Time), Ok(0.01));
        assert_eq!(parse_quantity("10ms", Dimension::Time), Ok(0.01));
        assert_eq!(
            parse_quantity("3 rad/s", Dimension::AngularVelocity),
            Ok(3.0)
        );
        assert_eq!(
            parse_quantity("-9.81 m/s²", Dimension::Acceleration),
            Ok(-9.81)
        );
        assert_eq!(parse_quantity("2 %", Dimension::Dimensionless), Ok(0.02));
        assert_eq!(parse_quantity("2 Hz", Dimension::Frequency), Ok(2.0));
        assert_eq!(parse_quantity("0.5 kHz", Dimension::Frequency), Ok(500.0));
        assert!(matches!(
            parse_quantity("2 Hz", Dimension::AngularVelocity),
            Err(UnitError::WrongDimension {
                found: Dimension::Frequency,
                ..
            })
        ));
    }

    #[test]
    fn rejects_wrong_units() {
        assert!(matches!(
            parse_quantity("6 N*m", Dimension::Angle),
            Err(UnitError::WrongDimension {
                found: Dimension::Torque,
                ..
            })
        ));
        assert!(matches!(
            parse_quantity("3 furlongs", Dimension::Angle),
            Err(UnitError::UnknownUnit(_))
        ));
        assert!(matches!(
            parse_quantity("deg", Dimension::Angle),
            Err(UnitError::BadNumber(_))
        ));
        assert!(matches!(
            parse_quantity("1e999", Dimension::Angle),
            Err(UnitError::NotFinite(_))
        ));
    }
}
