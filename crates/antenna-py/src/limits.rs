//! What the bindings refuse before they allocate or loop: a result beyond memory, a timing
//! beyond any benchmark, Python data nested deeper than any configuration. An allocation that
//! fails aborts the interpreter and a stack that overflows kills it: neither can be caught, so
//! each size an argument sets is checked here first, naming the argument.

use numpy::{AllowTypeChange, Element, PyArray, PyArrayLike};
use pyo3::prelude::*;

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

/// The most values an array argument is converted from (a list, or an array of another dtype):
/// numpy's `PyArrayLike` copies a 1-D one through a `Vec` sized by its length, which aborts the
/// interpreter when the allocation fails, and takes minutes for a billion Python floats. An
/// array of the engine's dtype is used in place and not bounded here (what is made of it is).
pub(crate) const MAX_CONVERTED_VALUES: u128 = 1 << 27;

/// An array argument as numpy's `PyArrayLike` (any array-like, converted to `T` if need be),
/// with the number of values to convert checked first: a `TooLargeError` past
/// [`MAX_CONVERTED_VALUES`] (pyo3 notes the argument's name on it).
pub(crate) struct ArrayArg<'py, T: Element, D: numpy::ndarray::Dimension>(
    pub PyArrayLike<'py, T, D, AllowTypeChange>,
);

pub(crate) type Array1<'py, T> = ArrayArg<'py, T, numpy::Ix1>;
pub(crate) type Array2<'py, T> = ArrayArg<'py, T, numpy::Ix2>;

impl<'py, T: Element, D: numpy::ndarray::Dimension> std::ops::Deref for ArrayArg<'py, T, D> {
    type Target = PyArrayLike<'py, T, D, AllowTypeChange>;

    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl<'a, 'py, T, D> FromPyObject<'a, 'py> for ArrayArg<'py, T, D>
where
    T: Element + 'py,
    D: numpy::ndarray::Dimension + 'py,
    Vec<T>: FromPyObject<'a, 'py>,
{
    type Error = PyErr;

    fn extract(ob: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if ob.cast::<PyArray<T, D>>().is_err() {
            // An ndarray's values, else a sequence's length (a list of rows: its rows).
            let values = ob
                .getattr(pyo3::intern!(ob.py(), "size"))
                .and_then(|s| s.extract::<u128>())
                .or_else(|_| ob.len().map(|n| n as u128));
            if let Ok(n) = values
                && n > MAX_CONVERTED_VALUES
            {
                return Err(errors::new_err(
                    Class::TooLarge,
                    format!(
                        "{n} values to convert (a list, or an array of another dtype): at most \
                         {MAX_CONVERTED_VALUES} are; an array of {} is used as it is",
                        std::any::type_name::<T>()
                    ),
                ));
            }
        }
        PyArrayLike::extract(ob).map(Self)
    }
}

/// The length of a list argument (a Python sequence), checked against `max` before pyo3
/// allocates a `Vec` of the length the sequence claims.
fn short_enough(value: &Bound<'_, PyAny>, max: usize) -> PyResult<()> {
    match value.len() {
        Ok(n) if n > max => Err(input(format!("{n} values; at most {max} are taken"))),
        _ => Ok(()),
    }
}

/// A polynomial's coefficients (`from_py_with`): no model in doubles has more.
pub(crate) fn coefficients(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let max = antenna_core::lti::MAX_DEGREE;
    match value.len() {
        Ok(n) if n > max + 1 => Err(input(format!(
            "{n} coefficients: degree {} exceeds the {max} a model in doubles keeps",
            n - 1
        ))),
        _ => value.extract(),
    }
}

/// A list of names (signals, truth fields; `from_py_with`): no recording has a thousand.
pub(crate) fn names(value: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    short_enough(value, 1024)?;
    value.extract()
}

/// [`names`], or None for None.
pub(crate) fn optional_names(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<String>>> {
    if value.is_none() {
        return Ok(None);
    }
    names(value).map(Some)
}

/// A run's mode switches, (tick, mode) pairs (`from_py_with`), or None for None: one a tick of
/// a day's run at most.
pub(crate) fn mode_switches(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<(u64, String)>>> {
    if value.is_none() {
        return Ok(None);
    }
    short_enough(value, 1 << 27)?;
    value.extract().map(Some)
}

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
