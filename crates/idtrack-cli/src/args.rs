//! Number arguments: every floating-point flag is parsed by one of these, so `nan`, `inf` and
//! (where a quantity must be positive) zero or negative values are refused by clap with the
//! flag's name, before any work starts.

/// A finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{s}` is not a finite number"))
    }
}

/// A finite number, as `f32`.
pub fn finite_f32(s: &str) -> Result<f32, String> {
    let v = finite(s)?;
    if v.abs() > f32::MAX as f64 {
        return Err(format!("`{s}` is out of range"));
    }
    Ok(v as f32)
}

/// A finite number greater than zero (a duration, a rate, a distance).
pub fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` must be greater than 0"))
    }
}

/// A finite number of at least zero.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` must not be negative"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_numbers_and_non_finite_values_are_refused() {
        for bad in ["nan", "NaN", "inf", "-inf", "1e999", "x", ""] {
            assert!(finite(bad).is_err(), "{bad}");
        }
        assert_eq!(finite(" -2.5 "), Ok(-2.5));
        assert!(positive("0").is_err() && positive("-1").is_err());
        assert_eq!(positive("0.1"), Ok(0.1));
        assert!(non_negative("-0.1").is_err());
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(finite_f32("1e300").is_err());
    }
}
