//! What the bindings refuse before they allocate or loop: a result beyond memory, a timing
//! beyond any benchmark, Python data nested deeper than any configuration. An allocation that
//! fails aborts the interpreter and a stack that overflows kills it: neither can be caught, so
//! each size an argument sets is checked here first, naming the argument.

use pyo3::PyResult;

use crate::errors::{self, Class, input};

/// The most memory one call's result may take. More is a mistake on the machines this runs
/// on, not a plan (a day of states and truth at 1 kHz takes about as much).
pub(crate) const MAX_RESULT_BYTES: u128 = 8 << 30;

/// Python data nested deeper than this is not a configuration (its deepest key is at depth 4,
/// an object's at 3); the bound stops a recursive dict before the stack does.
pub(crate) const MAX_DEPTH: usize = 32;

/// The most values a list of a configuration may hold (the longest, an object list or a
/// beam's damping ratios, holds hundreds).
pub(crate) const MAX_CONFIG_VALUES: usize = 1 << 20;

/// The most samples a timing takes: ten seconds of the slowest filter, well past a median.
pub(crate) const MAX_TIMED_SAMPLES: usize = 10_000_000;

/// `count` items of `bytes_each` bytes made for `argument`: `count` as a usize, or a
/// TooLargeError naming the argument when they would take more than [`MAX_RESULT_BYTES`].
pub(crate) fn sized(argument: &str, count: u128, bytes_each: u128) -> PyResult<usize> {
    let bytes = count.saturating_mul(bytes_each);
    if bytes > MAX_RESULT_BYTES {
        return Err(errors::new_err(
            Class::TooLarge,
            format!(
                "{argument} = {count} would need {} of memory; the limit is {} GiB",
                human(bytes),
                MAX_RESULT_BYTES >> 30
            ),
        ));
    }
    usize::try_from(count).map_err(|_| input(format!("{argument} = {count} is out of range")))
}

/// A timing of `samples` samples for `argument`, refused beyond [`MAX_TIMED_SAMPLES`].
pub(crate) fn timed(argument: &str, samples: usize) -> PyResult<usize> {
    if samples > MAX_TIMED_SAMPLES {
        return Err(input(format!(
            "{argument} = {samples}: a timing takes at most {MAX_TIMED_SAMPLES} samples"
        )));
    }
    Ok(samples)
}

fn human(bytes: u128) -> String {
    const UNITS: [&str; 6] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} bytes")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_told_in_the_unit_that_reads() {
        assert_eq!(human(512), "512 bytes");
        assert_eq!(human(3 << 30), "3.0 GiB");
        assert_eq!(human(24_000_000_000_000_000), "21.3 PiB");
    }
}
