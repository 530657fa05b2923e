//! Checkpoint files: the complete state of a run in a versioned binary
//! format.
//!
//! Layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `RODFLOWC` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 8 | hash of the configuration ([`crate::Config::hash`]) |
//! | 8 | step counter of the run (preparation and shear) |
//! | 8 | payload length |
//! | 4 | CRC-32 (IEEE) of the payload |
//! | 2 | length of the program version string, then the string |
//! | … | payload: the run state in postcard |
//!
//! Files live in `checkpoints/` of the run directory, named by the step
//! counter (`000000012345.ckpt`), written atomically (temporary file in
//! the same directory, fsync, rename); the newest `keep` are kept.

use serde::{de::DeserializeOwned, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const MAGIC: &[u8; 8] = b"RODFLOWC";
/// Version of the payload layout. postcard is not self-describing: bump
/// this whenever any serialised part of the run state (`RunState`,
/// `Simulation`, `Pair`, observers, config) changes, so that an old
/// checkpoint is refused with a clear message instead of misread.
/// 2: per-pair dissipated power, distribution observers.
/// 3: reciprocal masses and moments of inertia kept per particle.
/// 4: the measurement cadence. 5: the adaptive skin's range.
/// 6: `run.target_stderr` and `run.max_strain`.
/// 7: the time-series rows gained `q6` and `layering`.
/// 8: the observers as a list of registered observables.
/// 11: `run.max_overlap_ratio` and the contacts' summed overlap.
/// 12: the contact law as a model (`contact.law`, Hertz-Mindlin).
/// 13: the box control as a model (`BoxControl`: barostat, imposed volume),
/// the shear phase holding its schedule and observers, the derived
/// quantities in the run state.
pub const FORMAT_VERSION: u32 = 13;
const FIXED: usize = 8 + 4 + 8 + 8 + 8 + 4 + 2;

#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("not a rodflow checkpoint (bad magic number)")]
    BadMagic,
    #[error("checkpoint format version {found} is not supported (this program reads version {FORMAT_VERSION})")]
    Version { found: u32 },
    #[error("truncated: {found} bytes, the header announces {expected}")]
    Truncated { expected: usize, found: usize },
    #[error("checksum mismatch: the file is corrupt")]
    Checksum,
    #[error("cannot decode the state: {0}")]
    Decode(String),
    #[error("the state it holds is inconsistent: {0}")]
    Inconsistent(String),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// The header of a checkpoint.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    pub format_version: u32,
    pub config_hash: u64,
    pub step: u64,
    pub program_version: String,
}

/// Encode `state` with its header.
pub fn encode<T: Serialize>(state: &T, config_hash: u64, step: u64) -> Vec<u8> {
    let payload = postcard::to_stdvec(state).expect("run state serialises");
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let mut out = Vec::with_capacity(FIXED + version.len() + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&config_hash.to_le_bytes());
    out.extend_from_slice(&step.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32(&payload).to_le_bytes());
    out.extend_from_slice(&(version.len() as u16).to_le_bytes());
    out.extend_from_slice(version);
    out.extend_from_slice(&payload);
    out
}

/// Check and decode a checkpoint.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<(Header, T), CheckpointError> {
    if bytes.len() < FIXED {
        return Err(CheckpointError::Truncated {
            expected: FIXED,
            found: bytes.len(),
        });
    }
    if &bytes[..8] != MAGIC {
        return Err(CheckpointError::BadMagic);
    }
    let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().unwrap());
    let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().unwrap());
    let format_version = u32_at(8);
    if format_version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            found: format_version,
        });
    }
    let (config_hash, step, len, crc) = (u64_at(12), u64_at(20), u64_at(28) as usize, u32_at(36));
    let vlen = u16::from_le_bytes(bytes[40..42].try_into().unwrap()) as usize;
    let start = FIXED + vlen;
    let expected = start.saturating_add(len);
    if bytes.len() != expected {
        return Err(CheckpointError::Truncated {
            expected,
            found: bytes.len(),
        });
    }
    let payload = &bytes[start..];
    if crc32(payload) != crc {
        return Err(CheckpointError::Checksum);
    }
    let state =
        postcard::from_bytes(payload).map_err(|e| CheckpointError::Decode(e.to_string()))?;
    let header = Header {
        format_version,
        config_hash,
        step,
        program_version: String::from_utf8_lossy(&bytes[FIXED..start]).into_owned(),
    };
    Ok((header, state))
}

/// The checkpoint folder of a run directory.
pub fn folder(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints")
}

/// Write `bytes` as the checkpoint of `step`, then delete all but the
/// newest `keep`. Returns the new file.
pub fn write(run_dir: &Path, step: u64, bytes: &[u8], keep: usize) -> std::io::Result<PathBuf> {
    let dir = folder(run_dir);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(format!("{step:012}.ckpt"));
    super::write_atomic(&path, bytes)?;
    for (_, old) in list(run_dir).into_iter().skip(keep.max(1)) {
        std::fs::remove_file(old)?;
    }
    Ok(path)
}

/// Checkpoint files of a run directory, newest first.
pub fn list(run_dir: &Path) -> Vec<(u64, PathBuf)> {
    let mut out: Vec<(u64, PathBuf)> = std::fs::read_dir(folder(run_dir))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let path = e.path();
            let step = path
                .file_name()?
                .to_str()?
                .strip_suffix(".ckpt")?
                .parse()
                .ok()?;
            Some((step, path))
        })
        .collect();
    out.sort_by(|a, b| b.0.cmp(&a.0));
    out
}

/// The format version of the newest checkpoint of `run_dir`, when it is
/// newer than this program reads: the directory was written by a newer
/// rodflow, and this one must leave it alone (a sweep worker of an older
/// version would otherwise take its finished runs for broken ones).
pub fn newer_format(run_dir: &Path) -> Option<u32> {
    let (_, path) = list(run_dir).into_iter().next()?;
    let mut head = [0u8; 12];
    use std::io::Read;
    std::fs::File::open(path).ok()?.read_exact(&mut head).ok()?;
    let version = u32::from_le_bytes(head[8..12].try_into().expect("4 bytes"));
    (&head[..8] == MAGIC && version > FORMAT_VERSION).then_some(version)
}

/// A checkpoint that was read.
pub struct Loaded<T> {
    pub path: PathBuf,
    pub header: Header,
    pub state: T,
    /// Newer checkpoints that could not be read, with the reason.
    pub skipped: Vec<(PathBuf, CheckpointError)>,
}

/// A decoded state that can say whether it holds together (array lengths,
/// indices in range, finite values): a checksum stops accidents, not a
/// file altered with its checksum recomputed.
pub trait Consistent {
    fn check(&self) -> Result<(), String>;
}

/// [`decode`], then [`Consistent::check`].
pub fn decode_checked<T: DeserializeOwned + Consistent>(
    bytes: &[u8],
) -> Result<(Header, T), CheckpointError> {
    let (header, state) = decode::<T>(bytes)?;
    state.check().map_err(CheckpointError::Inconsistent)?;
    Ok((header, state))
}

/// The newest checkpoint of `run_dir` that reads back intact and
/// consistent; `None` if there is none.
pub fn newest_valid<T: DeserializeOwned + Consistent>(run_dir: &Path) -> Option<Loaded<T>> {
    let mut skipped = Vec::new();
    for (_, path) in list(run_dir) {
        match std::fs::read(&path)
            .map_err(CheckpointError::from)
            .and_then(|b| decode_checked(&b))
        {
            Ok((header, state)) => {
                return Some(Loaded {
                    path,
                    header,
                    state,
                    skipped,
                })
            }
            Err(e) => skipped.push((path, e)),
        }
    }
    None
}

/// CRC-32 (IEEE 802.3, reflected, as in zlib and PNG).
pub fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = !0u32;
    for &b in bytes {
        c = TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_of_the_check_string() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn round_trip_and_corruption() {
        let state: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let bytes = encode(&state, 42, 7);
        let (h, back): (Header, Vec<f64>) = decode(&bytes).unwrap();
        assert_eq!((h.config_hash, h.step), (42, 7));
        assert_eq!(back, state);
        assert!(matches!(
            decode::<Vec<f64>>(&bytes[..bytes.len() - 1]),
            Err(CheckpointError::Truncated { .. })
        ));
        let mut flipped = bytes.clone();
        let k = flipped.len() - 20;
        flipped[k] ^= 0x10;
        assert!(matches!(
            decode::<Vec<f64>>(&flipped),
            Err(CheckpointError::Checksum)
        ));
        let mut magic = bytes;
        magic[0] = b'X';
        assert!(matches!(
            decode::<Vec<f64>>(&magic),
            Err(CheckpointError::BadMagic)
        ));
    }

    impl Consistent for u64 {
        fn check(&self) -> Result<(), String> {
            (*self != 13)
                .then_some(())
                .ok_or_else(|| "13 is refused".into())
        }
    }

    #[test]
    fn keeps_the_newest() {
        let dir = tempfile::tempdir().unwrap();
        for step in [5u64, 10, 15] {
            write(dir.path(), step, &encode(&step, 0, step), 2).unwrap();
        }
        let steps: Vec<u64> = list(dir.path()).into_iter().map(|(s, _)| s).collect();
        assert_eq!(steps, vec![15, 10]);
        std::fs::write(folder(dir.path()).join("000000000015.ckpt"), b"junk").unwrap();
        let l: Loaded<u64> = newest_valid(dir.path()).unwrap();
        assert_eq!(l.state, 10);
        assert_eq!(l.skipped.len(), 1);
        // A checkpoint that decodes but is inconsistent is skipped too.
        write(dir.path(), 20, &encode(&13u64, 0, 20), 3).unwrap();
        let l: Loaded<u64> = newest_valid(dir.path()).unwrap();
        assert_eq!(l.state, 10);
        assert!(
            matches!(&l.skipped[0].1, CheckpointError::Inconsistent(w) if w == "13 is refused")
        );
    }
}
