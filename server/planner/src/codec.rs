//! Files: the bincode body of [`repose_proto::codec`] (the one codec) inside a
//! framed, checksummed, versioned container, written atomically.
//!
//! Frame: `magic (8) | format version (u32 LE) | payload length (u64 LE) |
//! SHA-256 of the payload (32) | payload`. A reader rejects a wrong magic, an unknown
//! version, a truncated or over-long file, and a payload whose checksum differs,
//! each with its own error; nothing half-written is ever at the final path (write
//! to a temporary file in the same directory, flush, rename).

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

/// Header size: magic + version + length + checksum.
const HEADER: usize = 8 + 4 + 8 + 32;

/// Why bytes could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: not a {expected} file (wrong magic bytes)")]
    Magic { path: PathBuf, expected: &'static str },
    #[error("{path}: format version {found}, this build reads version {supported}")]
    Version { path: PathBuf, found: u32, supported: u32 },
    #[error("{path}: truncated: {found} bytes, the header announces {expected}")]
    Truncated { path: PathBuf, found: usize, expected: usize },
    #[error("{path}: corrupt: the payload checksum does not match")]
    Checksum { path: PathBuf },
    #[error("{path}: cannot decode the payload: {message}")]
    Decode { path: PathBuf, message: String },
    #[error("cannot encode: {0}")]
    Encode(String),
}

/// What a framed file is: its magic bytes, a name for messages, its version.
#[derive(Debug, Clone, Copy)]
pub struct Format {
    pub magic: [u8; 8],
    pub name: &'static str,
    pub version: u32,
}

/// Encodes `value` as a bare bincode payload (no frame): for digests and wire use.
pub fn to_bytes<T: Serialize>(value: &T) -> Result<Vec<u8>, CodecError> {
    repose_proto::codec::try_encode(value).map_err(CodecError::Encode)
}

/// SHA-256 of some bytes, as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Encodes `value` in the frame of `format`.
pub fn encode_framed<T: Serialize>(format: &Format, value: &T) -> Result<Vec<u8>, CodecError> {
    let payload = to_bytes(value)?;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&format.magic);
    out.extend_from_slice(&format.version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(&payload));
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Payloads from this size are hashed on a thread of their own.
const BESIDE_FROM: usize = 4 << 20;

/// Decodes a framed value; `path` names the source in errors.
pub fn decode_framed<T: DeserializeOwned>(
    format: &Format,
    bytes: &[u8],
    path: &Path,
) -> Result<T, CodecError> {
    let path_buf = || path.to_owned();
    if bytes.len() < 8 || bytes[..8] != format.magic {
        return Err(CodecError::Magic { path: path_buf(), expected: format.name });
    }
    if bytes.len() < HEADER {
        return Err(CodecError::Truncated { path: path_buf(), found: bytes.len(), expected: HEADER });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != format.version {
        return Err(CodecError::Version { path: path_buf(), found: version, supported: format.version });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
    let expected = HEADER.saturating_add(len);
    if bytes.len() != expected {
        return Err(CodecError::Truncated { path: path_buf(), found: bytes.len(), expected });
    }
    let payload = &bytes[HEADER..];
    // A large payload's checksum on a thread beside the decoding, not before it:
    // a graph's 100 MB take 70 ms to hash, and a damaged payload only decodes to
    // something thrown away (or to a decoding error, which the checksum's outranks).
    let intact = || Sha256::digest(payload).as_slice() == &bytes[20..52];
    let (intact, value) = if payload.len() < BESIDE_FROM {
        (intact(), repose_proto::codec::decode(payload))
    } else {
        std::thread::scope(|s| {
            let hashing = s.spawn(intact);
            let value = repose_proto::codec::decode(payload);
            (hashing.join().unwrap_or(false), value)
        })
    };
    if !intact {
        return Err(CodecError::Checksum { path: path_buf() });
    }
    value.map_err(|e| CodecError::Decode { path: path_buf(), message: e.0 })
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced, then
/// renamed over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CodecError> {
    let io = |error| CodecError::Io { path: path.to_owned(), error };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // The writer's process and a count: two threads of one process writing the same
    // file (two tests preparing one object) must not share a temporary.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Removes the temporary files [`write_atomic`] left in `dir` when its writer
/// died mid-write (killed before the rename): `.NAME.PID-N.tmp` whose process is
/// gone. Where `/proc` is missing nothing is removed. Returns how many went.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    if !Path::new("/proc/self").exists() {
        return 0;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    entries
        .filter_map(Result::ok)
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(stem) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else {
                return false;
            };
            let pid = stem.rsplit('.').next().and_then(|p| p.split('-').next()?.parse::<u32>().ok());
            pid.is_some_and(|pid| pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists())
        })
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// Reads a framed file.
pub fn read_framed<T: DeserializeOwned>(format: &Format, path: &Path) -> Result<T, CodecError> {
    let bytes = std::fs::read(path).map_err(|error| CodecError::Io { path: path.to_owned(), error })?;
    decode_framed(format, &bytes, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: Format = Format { magic: *b"REPOTEST", name: "test", version: 3 };

    #[test]
    fn frame_round_trips_and_rejects_damage() {
        let value = (vec![1.5f64, -2.0, 3.25], "grasp".to_string(), 42u32);
        let bytes = encode_framed(&F, &value).unwrap();
        let p = Path::new("x");
        let back: (Vec<f64>, String, u32) = decode_framed(&F, &bytes, p).unwrap();
        assert_eq!(back, value);
        assert!(matches!(
            decode_framed::<(Vec<f64>, String, u32)>(&F, &bytes[..bytes.len() - 1], p),
            Err(CodecError::Truncated { .. })
        ));
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert!(matches!(
            decode_framed::<(Vec<f64>, String, u32)>(&F, &flipped, p),
            Err(CodecError::Checksum { .. })
        ));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(matches!(
            decode_framed::<(Vec<f64>, String, u32)>(&F, &magic, p),
            Err(CodecError::Magic { .. })
        ));
        let other = Format { version: 4, ..F };
        assert!(matches!(
            decode_framed::<(Vec<f64>, String, u32)>(&other, &bytes, p),
            Err(CodecError::Version { found: 3, .. })
        ));
        // A payload hashed beside its decoding: damage anywhere is still caught,
        // the checksum's error ahead of the decoder's.
        let big: Vec<u32> = (0..(BESIDE_FROM as u32 / 2)).collect();
        let bytes = encode_framed(&F, &big).unwrap();
        assert!(bytes.len() > BESIDE_FROM);
        assert_eq!(decode_framed::<Vec<u32>>(&F, &bytes, p).unwrap(), big);
        for at in [HEADER + 1, bytes.len() / 2, bytes.len() - 1] {
            let mut damaged = bytes.clone();
            damaged[at] ^= 0x80;
            assert!(
                matches!(decode_framed::<Vec<u32>>(&F, &damaged, p), Err(CodecError::Checksum { .. })),
                "byte {at}"
            );
        }
    }

    /// Two threads writing one file at once (two tests preparing one object) both
    /// succeed, and the file is whole: one writer's bytes, never a mix or nothing.
    #[test]
    fn concurrent_writers_of_one_file_each_write_it_whole() {
        let dir = std::env::temp_dir().join(format!("repose-atomic-{}", std::process::id()));
        let path = dir.join("same.bin");
        let (a, b) = (vec![1u8; 1 << 20], vec![2u8; 1 << 20]);
        std::thread::scope(|s| {
            for bytes in [&a, &b] {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(path, bytes).expect("every write succeeds");
                    }
                });
            }
        });
        let found = std::fs::read(&path).unwrap();
        assert!(found == a || found == b, "a mixed file");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(Result::ok).collect();
        assert_eq!(left.len(), 1, "temporaries left: {left:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
