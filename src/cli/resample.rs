//! `mcl resample`: offspring counts of a resampling scheme over repeated trials.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use mcl_resample::{Resampler, Scheme, offspring_counts, stream_rng};

use super::args::FloatList;

/// Resample a weight vector and print the offspring count of each index, one trial per line.
///
/// Weights need not sum to 1; they must be finite, non-negative and not all zero. Each line has
/// one count per weight, comma-separated, in index order; the counts of a line sum to --count
/// (default: the number of weights, at most 100,000,000). The generator for --seed S is
/// `mcl_resample::stream_rng(S, 0, 0)`; each trial draws one u64 from it.
#[derive(Debug, clap::Args)]
pub(crate) struct ResampleArgs {
    /// The resampling scheme.
    #[arg(long, value_enum)]
    scheme: SchemeArg,
    /// The weights, comma-separated (e.g. 0.1,0.5,0.4).
    #[arg(
        long,
        value_name = "W1,W2,...",
        allow_hyphen_values = true,
        required_unless_present = "weights_file",
        conflicts_with = "weights_file"
    )]
    weights: Option<FloatList>,
    /// A file of weights separated by commas, spaces or newlines; `#` starts a comment. An
    /// empty field (`1,,2`, or a comma at the start or end of a line) is an error, as in
    /// --weights; errors name the file, line and field.
    #[arg(long, value_name = "F")]
    weights_file: Option<PathBuf>,
    /// How many trials (output lines), at most 1e9.
    #[arg(long, value_name = "T", default_value_t = 1)]
    trials: u64,
    /// The seed of the generator.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Draws per trial (the new particle count), 1 to 100,000,000 (4 bytes of memory each);
    /// default: the number of weights.
    #[arg(long, value_name = "M")]
    count: Option<usize>,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum SchemeArg {
    Multinomial,
    Stratified,
    Systematic,
    Residual,
}

impl From<SchemeArg> for Scheme {
    fn from(s: SchemeArg) -> Self {
        match s {
            SchemeArg::Multinomial => Scheme::Multinomial,
            SchemeArg::Stratified => Scheme::Stratified,
            SchemeArg::Systematic => Scheme::Systematic,
            SchemeArg::Residual => Scheme::Residual,
        }
    }
}

/// The largest --count: 1e8 draws take 400 MB for the ancestor indices.
const MAX_COUNT: usize = 100_000_000;

/// The largest --trials: 1e9 lines (of at least two bytes each: some gigabytes of output, hours
/// of work; 1.8e19 ran until it was killed).
const MAX_TRIALS: u64 = 1_000_000_000;

/// Reads weights from a file: numbers separated by commas or whitespace; `#` starts a comment.
///
/// Strict like --weights: every comma-separated field must hold a number, and each weight must
/// be finite and ≥ 0. Errors name the file, the 1-based line and the 1-based field (the n-th
/// number on the line); bytes that are not UTF-8 are reported with their line and column.
fn read_weights_file(path: &Path) -> anyhow::Result<Vec<f64>> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("--weights-file {}: cannot read", path.display()))?;
    let at = |line: usize| format!("--weights-file {}: line {line}", path.display());
    let mut weights = Vec::new();
    for (line_no, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_no + 1;
        let line = std::str::from_utf8(raw).map_err(|e| {
            anyhow::anyhow!(
                "{}, column {}: not valid UTF-8 text",
                at(line_no),
                e.valid_up_to() + 1
            )
        })?;
        // A byte-order mark (as some editors write) is not part of the first number.
        let line = if line_no == 1 {
            line.strip_prefix('\u{feff}').unwrap_or(line)
        } else {
            line
        };
        let line = line.split('#').next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        let mut field = 0;
        for part in line.split(',') {
            let mut items = part.split_whitespace().peekable();
            if items.peek().is_none() {
                bail!(
                    "{}, field {}: empty field (nothing between two commas, or a comma at the \
                     start or end of the line)",
                    at(line_no),
                    field + 1
                );
            }
            for item in items {
                field += 1;
                let v: f64 = item.parse().map_err(|_| {
                    anyhow::anyhow!("{}, field {field}: {item:?} is not a number", at(line_no))
                })?;
                if !v.is_finite() {
                    bail!(
                        "{}, field {field}: weight {item:?} is not finite",
                        at(line_no)
                    );
                }
                if v < 0.0 {
                    bail!("{}, field {field}: weight {item} is negative", at(line_no));
                }
                weights.push(v);
            }
        }
    }
    if weights.is_empty() {
        bail!("--weights-file {}: no weights found", path.display());
    }
    Ok(weights)
}

/// Runs `mcl resample`.
pub(crate) fn run(args: ResampleArgs) -> anyhow::Result<()> {
    let (weights, source) = match (&args.weights, &args.weights_file) {
        (Some(w), _) => (w.0.clone(), "--weights".to_string()),
        (None, Some(path)) => (
            read_weights_file(path)?,
            format!("--weights-file {}", path.display()),
        ),
        (None, None) => bail!("give the weights with --weights W1,W2,... or --weights-file F"),
    };
    let n = weights.len();
    let m = args.count.unwrap_or(n);
    if m == 0 {
        bail!("--count must be at least 1, got 0");
    }
    if m > MAX_COUNT {
        bail!(
            "--count {m} is too large: at most {MAX_COUNT} draws per trial (each takes 4 bytes; \
             {m} would need {} bytes)",
            (m as u128) * 4
        );
    }
    if args.trials > MAX_TRIALS {
        bail!(
            "--trials {} is too large: at most {MAX_TRIALS} trials (one output line each)",
            args.trials
        );
    }
    let resampler = Resampler::new(args.scheme.into());
    let mut rng = stream_rng(args.seed, 0, 0);
    let mut ancestors = vec![0u32; m];
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut line = String::new();
    for _ in 0..args.trials {
        resampler
            .ancestors_from_weights(&weights, &mut ancestors, &mut rng)
            .with_context(|| format!("{source}: cannot resample"))?;
        let counts = offspring_counts(&ancestors, n)?;
        line.clear();
        for (i, c) in counts.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            write!(line, "{c}")?;
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    out.flush()?;
    Ok(())
}
