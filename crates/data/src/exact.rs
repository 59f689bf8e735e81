//! `#[serde(deserialize_with = …)]` helpers for fixed-length number arrays in TOML files (the
//! run config, the scenario): serde's own `[f64; N]` reads the first `N` elements of a longer
//! array and ignores the rest, which would silently drop input. These read the whole array and
//! refuse any other length, naming both.

use serde::{Deserialize, Deserializer};

/// An array of exactly `N` numbers.
///
/// # Errors
/// The deserializer's error `expected an array of exactly N numbers, found M`.
///
/// # Example
/// ```
/// #[derive(serde::Deserialize)]
/// struct Pose {
///     #[serde(deserialize_with = "mcl_data::exact::array")]
///     p: [f64; 3],
/// }
/// assert!(toml::from_str::<Pose>("p = [1.0, 2.0, 3.0]").is_ok());
/// let e = toml::from_str::<Pose>("p = [1.0, 2.0, 3.0, 4.0]").err().unwrap();
/// assert!(e.to_string().contains("expected an array of exactly 3 numbers, found 4"));
/// ```
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; N]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "expected an array of exactly {N} numbers, found {}",
            v.len()
        ))
    })
}

/// An optional array of exactly `N` numbers (with `#[serde(default)]` for a missing key).
///
/// # Errors
/// As [`array()`].
pub fn optional<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    array(d).map(Some)
}

/// A list of arrays of exactly `N` numbers each.
///
/// # Errors
/// `element i: expected an array of exactly N numbers, found M` for the first wrong one.
pub fn list<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Vec<[f64; N]>, D::Error> {
    let v = Vec::<Vec<f64>>::deserialize(d)?;
    v.iter()
        .enumerate()
        .map(|(i, a)| {
            <[f64; N]>::try_from(a.as_slice()).map_err(|_| {
                serde::de::Error::custom(format!(
                    "element {i}: expected an array of exactly {N} numbers, found {}",
                    a.len()
                ))
            })
        })
        .collect()
}
