//! Argument types shared by the subcommands.

use anyhow::Context;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A comma-separated list of finite numbers, such as `1,2,0.3`.
///
/// Parsing names the offending item, so clap's message reads
/// `invalid value '1,x' for '--pose <X,Y,THETA>': item 2 ("x") is not a number`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FloatList(pub(crate) Vec<f64>);

impl FromStr for FloatList {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.trim().is_empty() {
            return Err("expected a comma-separated list of numbers, got nothing".into());
        }
        s.split(',')
            .enumerate()
            .map(|(i, item)| {
                let item = item.trim();
                let v: f64 = item
                    .parse()
                    .map_err(|_| format!("item {} ({item:?}) is not a number", i + 1))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(format!("item {} ({item:?}) is not finite", i + 1))
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(FloatList)
    }
}

impl fmt::Display for FloatList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let items: Vec<String> = self.0.iter().map(|v| num(*v)).collect();
        f.write_str(&items.join(","))
    }
}

/// The largest magnitude accepted for a length (m), speed, time (s), signature, noise
/// coefficient or variance given on the command line: 1e9, far beyond any robot, and small
/// enough that the squares and products the models form stay finite.
pub(crate) const MAX_MAGNITUDE: f64 = 1e9;

/// The largest |angle| (rad) accepted on the command line: 1e6. Up to there the reduction to
/// (−π, π] is accurate to 1e-9 rad; beyond, f64 cannot hold the remainder mod 2π (at 1e17 the
/// spacing of f64 values exceeds 2π).
pub(crate) const MAX_ANGLE: f64 = 1e6;

/// What a command-line number is, for its range check ([`FloatList::check`], [`check_value`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Quantity {
    /// A length, speed, time, signature, coefficient or variance: |v| ≤ [`MAX_MAGNITUDE`].
    Magnitude,
    /// An angle or angular rate × time (rad): |v| ≤ [`MAX_ANGLE`].
    Angle,
}

/// A number for a message: the shorter of the plain and the exponent form, both exact (so
/// `1e308` is not printed with 309 digits, and `1e9` reads as a bound).
pub(crate) fn num(v: f64) -> String {
    let (plain, exp) = (v.to_string(), format!("{v:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}

/// Checks one value against the bound of its [`Quantity`]; `what` names it in the error, e.g.
/// `--pose 0,0,1e17: theta`.
pub(crate) fn check_value(what: &str, value: f64, quantity: Quantity) -> anyhow::Result<()> {
    let (bound, unit) = match quantity {
        Quantity::Magnitude => (MAX_MAGNITUDE, ""),
        Quantity::Angle => (MAX_ANGLE, " rad"),
    };
    if value.abs() > bound {
        anyhow::bail!(
            "{what} = {} is out of range: its magnitude must be at most {}{unit}",
            num(value),
            num(bound)
        );
    }
    Ok(())
}

impl FloatList {
    /// The values, checked to number exactly `N`; `flag` names the option in the error.
    pub(crate) fn exactly<const N: usize>(&self, flag: &str) -> anyhow::Result<[f64; N]> {
        <[f64; N]>::try_from(self.0.as_slice()).map_err(|_| {
            anyhow::anyhow!(
                "{flag} takes {N} comma-separated numbers, got {} ({self})",
                self.0.len()
            )
        })
    }

    /// The values, checked to number between `min` and `max`; `flag` names the option.
    pub(crate) fn between(&self, flag: &str, min: usize, max: usize) -> anyhow::Result<&[f64]> {
        let n = self.0.len();
        if n < min || n > max {
            anyhow::bail!("{flag} takes {min} to {max} comma-separated numbers, got {n} ({self})");
        }
        Ok(&self.0)
    }

    /// Checks each value against the bound of its quantity (`items[i]`: its name and
    /// [`Quantity`]; values beyond `items` are not checked); `flag` names the option.
    pub(crate) fn check(&self, flag: &str, items: &[(&str, Quantity)]) -> anyhow::Result<()> {
        for (&v, &(name, q)) in self.0.iter().zip(items) {
            check_value(&format!("{flag} {self}: {name}"), v, q)?;
        }
        Ok(())
    }
}

/// Where a dataset comes from: a native folder, or one robot of an MRCLAM folder. Shared by
/// the commands that read one (`run`, `calibrate`).
#[derive(Clone, Debug, Default, clap::Args)]
pub(crate) struct DatasetArgs {
    /// A native dataset folder (manifest.toml + CSV files).
    #[arg(value_name = "DATASET", conflicts_with = "mrclam")]
    pub(crate) dataset: Option<PathBuf>,
    /// An MRCLAM dataset folder (e.g. .../MRCLAM_Dataset7); needs --robot.
    #[arg(long, value_name = "DIR", requires = "robot")]
    pub(crate) mrclam: Option<PathBuf>,
    /// Which robot of the MRCLAM folder (1 to 5).
    #[arg(long, value_name = "R", requires = "mrclam", value_parser = clap::value_parser!(u8).range(1..=5))]
    pub(crate) robot: Option<u8>,
}

impl DatasetArgs {
    /// The dataset and how it was named on the command line, or `None` when neither a folder
    /// nor `--mrclam` was given.
    pub(crate) fn load(&self) -> anyhow::Result<Option<(mcl_data::Dataset, String)>> {
        match (&self.mrclam, &self.dataset) {
            (Some(dir), _) => {
                let robot = self.robot.context("--mrclam needs --robot R (1 to 5)")?;
                let (d, _report) = mcl_data::read_mrclam(dir, robot).with_context(|| {
                    format!("--mrclam {}: cannot read robot {robot}", dir.display())
                })?;
                Ok(Some((d, format!("--mrclam DIR --robot {robot}"))))
            }
            (None, Some(dir)) => {
                if let Some(r) = self.robot {
                    anyhow::bail!(
                        "--robot {r} applies only with --mrclam DIR; DATASET {} is a native \
                         folder, which holds one robot",
                        dir.display()
                    );
                }
                let d = mcl_data::read_native(dir).with_context(|| {
                    format!("DATASET {}: cannot read the dataset", dir.display())
                })?;
                Ok(Some((d, "DATASET".to_string())))
            }
            (None, None) => Ok(None),
        }
    }
}

/// A `mcl run` configuration from `--config FILE`, or the defaults without one.
pub(crate) fn load_run_config(path: Option<&Path>) -> anyhow::Result<mcl::run::RunConfig> {
    match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("--config {}: cannot read the file", path.display()))?;
            mcl::run::RunConfig::from_toml(&text)
                .with_context(|| format!("--config {}", path.display()))
        }
        None => Ok(mcl::run::RunConfig::default()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names_bad_items() {
        assert_eq!(
            "1, 2,-0.5".parse::<FloatList>(),
            Ok(FloatList(vec![1.0, 2.0, -0.5]))
        );
        let e = "1,x".parse::<FloatList>().unwrap_err();
        assert!(e.contains("item 2") && e.contains("\"x\""), "{e}");
        assert!(
            "1,inf"
                .parse::<FloatList>()
                .unwrap_err()
                .contains("not finite")
        );
        assert!("".parse::<FloatList>().is_err());
        let l = FloatList(vec![1.0, 2.0]);
        assert!(
            l.exactly::<3>("--pose")
                .unwrap_err()
                .to_string()
                .contains("--pose takes 3")
        );
        assert_eq!(l.exactly::<2>("--pose").unwrap(), [1.0, 2.0]);
    }

    #[test]
    fn range_checks_name_the_item_and_the_bound() {
        use Quantity::{Angle, Magnitude};
        let l: FloatList = "1e308,0,1e17".parse().unwrap();
        let e = l
            .check("--pose", &[("x", Magnitude), ("y", Magnitude)])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--pose 1e308,0,1e17: x = 1e308 is out of range: its magnitude must be at most 1e9"
        );
        let l: FloatList = "1,0,1e17".parse().unwrap();
        let e = l
            .check(
                "--pose",
                &[("x", Magnitude), ("y", Magnitude), ("theta", Angle)],
            )
            .unwrap_err()
            .to_string();
        assert!(
            e.ends_with("theta = 1e17 is out of range: its magnitude must be at most 1e6 rad"),
            "{e}"
        );
        assert!(
            l.check("--pose", &[("x", Magnitude), ("y", Magnitude)])
                .is_ok()
        );
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(1234567.0), "1234567");
        assert_eq!(num(1e9), "1e9");
        assert_eq!(num(-1e-300), "-1e-300");
    }
}
