//! Pickling of the engine's values (`pickle`, `copy.deepcopy`, `multiprocessing`, Ray).
//!
//! A value's `__reduce__` gives `(_engine._restore, (kind, state))`. The state is the value's
//! whole serde form (a twin's beam, contacts and noise generator included, so that it resumes
//! bit for bit) in postcard, behind a header: a tag, the kind, the engine's version (the form
//! follows the structs, which change between versions) and a CRC-32 of the payload. A damaged,
//! foreign or other-version state is refused with an `InputError` saying which, never read as
//! a wrong state; like every pickle it is trusted input otherwise (pickle runs code anyway).

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::errors::{self, Class};

const MAGIC: &[u8; 8] = b"antenna\0";
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The state of `value` of `kind`: header, then payload.
pub(crate) fn dump<'py, T: Serialize>(
    py: Python<'py>,
    kind: &str,
    value: &T,
) -> PyResult<Bound<'py, PyBytes>> {
    let payload = postcard::to_stdvec(value)
        .map_err(|e| errors::new_err(Class::Antenna, format!("cannot pickle a {kind}: {e}")))?;
    let mut out = Vec::with_capacity(payload.len() + 64);
    out.extend_from_slice(MAGIC);
    for field in [kind.as_bytes(), VERSION.as_bytes()] {
        out.push(field.len() as u8);
        out.extend_from_slice(field);
    }
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(PyBytes::new(py, &out))
}

/// The value of `kind` in `state`, checked against its header.
pub(crate) fn load<T: DeserializeOwned>(kind: &str, state: &[u8]) -> PyResult<T> {
    let refuse = |why: String| errors::new_err(Class::Input, format!("a pickled {kind}: {why}"));
    let rest = state
        .strip_prefix(MAGIC.as_slice())
        .ok_or_else(|| refuse("not an antenna engine's state".into()))?;
    let (found_kind, rest) = field(rest).ok_or_else(|| refuse("its header is cut".into()))?;
    let (version, rest) = field(rest).ok_or_else(|| refuse("its header is cut".into()))?;
    if found_kind != kind.as_bytes() {
        let found = String::from_utf8_lossy(found_kind);
        return Err(refuse(format!("the state is a {found}'s")));
    }
    if version != VERSION.as_bytes() {
        let found = String::from_utf8_lossy(version);
        return Err(refuse(format!(
            "pickled by engine {found}, this is {VERSION} (the form follows the version)"
        )));
    }
    let (crc, payload) = rest
        .split_first_chunk::<4>()
        .ok_or_else(|| refuse("its header is cut".into()))?;
    if crc32fast::hash(payload) != u32::from_le_bytes(*crc) {
        return Err(refuse(format!(
            "damaged: its checksum does not match its {} bytes",
            payload.len()
        )));
    }
    let (value, left) = postcard::take_from_bytes::<T>(payload)
        .map_err(|e| refuse(format!("its state does not decode: {e}")))?;
    if !left.is_empty() {
        return Err(refuse(format!("{} bytes after its state", left.len())));
    }
    Ok(value)
}

/// One length-prefixed field of the header, and what follows it.
fn field(bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    let (&n, rest) = bytes.split_first()?;
    (rest.len() >= n as usize).then(|| rest.split_at(n as usize))
}

/// What a value's `__reduce__` returns: `(_engine._restore, (kind, state))`.
pub(crate) type Reduced<'py> = (Bound<'py, PyAny>, (&'static str, Bound<'py, PyBytes>));

pub(crate) fn reduce<'py, T: Serialize>(
    py: Python<'py>,
    kind: &'static str,
    value: &T,
) -> PyResult<Reduced<'py>> {
    let restore = py.import("antenna._engine")?.getattr("_restore")?;
    Ok((restore, (kind, dump(py, kind, value)?)))
}
