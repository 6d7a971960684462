//! Snapshots for pickling: a core object's whole state (parameters, configuration, every
//! stage's memory and scratch) as bytes, read back bit for bit.
//!
//! The bytes are `phri` + a format version + the kind of object, then the object in postcard
//! (serde's compact binary format: f64 as their 8 bytes, lengths as varints; the core's
//! `serde` feature derives what it writes). A blob of another kind, version or length, or one
//! that does not decode, is refused with a `PhriError` naming `state`. Like every pickle, a
//! blob is trusted: it is what this module wrote.

use phri_core::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;

const MAGIC: &[u8; 4] = b"phri";
/// Bumped whenever a serialized type changes shape: an old blob is then refused, not misread.
const VERSION: u8 = 2;
const HEADER: usize = MAGIC.len() + 2;

/// What a blob holds (its sixth byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Kind {
    Controller = 1,
    Plant = 2,
}

fn refused(reason: String) -> Error {
    Error::Invalid {
        arg: "state",
        reason,
    }
}

/// The snapshot of `value`.
pub(crate) fn encode<T: Serialize>(kind: Kind, value: &T) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[VERSION, kind as u8]);
    postcard::to_extend(value, out).map_err(|e| refused(format!("cannot be written: {e}")))
}

/// The object of a snapshot written by [`encode`] with the same `kind`.
pub(crate) fn decode<T: DeserializeOwned>(kind: Kind, blob: &[u8]) -> Result<T> {
    if blob.len() < HEADER || &blob[..MAGIC.len()] != MAGIC {
        return Err(refused("not a phri snapshot".into()));
    }
    let (version, found) = (blob[MAGIC.len()], blob[MAGIC.len() + 1]);
    if version != VERSION {
        return Err(refused(format!(
            "snapshot format {version}, this build reads format {VERSION}"
        )));
    }
    if found != kind as u8 {
        return Err(refused(format!(
            "a snapshot of another kind of object (kind {found}, expected {kind:?})"
        )));
    }
    let (value, rest) = postcard::take_from_bytes::<T>(&blob[HEADER..])
        .map_err(|e| refused(format!("a damaged {kind:?} snapshot: {e}")))?;
    if !rest.is_empty() {
        return Err(refused(format!(
            "a damaged {kind:?} snapshot: {} bytes after its end",
            rest.len()
        )));
    }
    Ok(value)
}
