//! The one bincode codec of repose (bincode 2, serde, standard configuration, a
//! size limit): every message on the wire and every file's body (the planner's
//! framed files wrap it) goes through here.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Largest message or file body accepted, bytes (a default stick graph is 40 MB).
pub const LIMIT: usize = 512 << 20;

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<LIMIT>()
}

/// Why bytes could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("undecodable message: {0}")]
pub struct DecodeError(pub String);

pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    try_encode(value).expect("serde values encode")
}

/// Encodes `value`, reporting (rather than panicking on) a value serde cannot encode.
pub fn try_encode<T: Serialize>(value: &T) -> Result<Vec<u8>, String> {
    bincode::serde::encode_to_vec(value, config()).map_err(|e| e.to_string())
}

/// Decodes `bytes` whole: trailing bytes are an error too.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    let (value, used) =
        bincode::serde::decode_from_slice(bytes, config()).map_err(|e| DecodeError(e.to_string()))?;
    if used != bytes.len() {
        return Err(DecodeError(format!("{} trailing bytes", bytes.len() - used)));
    }
    Ok(value)
}
