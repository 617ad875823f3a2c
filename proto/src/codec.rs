//! The codecs of repose's wire: bincode 2 (serde, standard configuration, a size
//! limit) for Rust programs and every file's body (the planner's framed files wrap
//! it), and JSON for everyone else ([`Format::Json`]: the same serde form, its
//! contract in `proto/schema/`, see [`crate::schema`]). Every message on the wire
//! goes through here.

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

/// Encodes `value` in bincode.
///
/// # Panics
/// Where serde cannot encode `value`, which no repose type does ([`try_encode`]
/// reports it instead).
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

/// How one message is encoded. A query asks for JSON by the Zenoh encoding of its
/// payload ([`Format::JSON_ENCODING`]) or, with or without a payload, by the
/// selector parameter `format=json`; its answer comes in the format it asked in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// bincode 2 ([`encode`], [`decode`]): the default, compact, for Rust programs.
    #[default]
    Bincode,
    /// serde's JSON form of the same types: structs as objects, enums externally
    /// tagged (`{"NoPath": ["Combined", "why"]}`, a reply `{"Ok": …}` or `{"Err": …}`).
    Json,
}

impl Format {
    /// The Zenoh encoding that marks a JSON payload.
    pub const JSON_ENCODING: &'static str = "application/json";
    /// The selector parameter that asks for JSON: `…/plan?format=json`.
    pub const JSON_PARAMETER: (&'static str, &'static str) = ("format", "json");

    /// Encodes `value` in this format (JSON writes a non-finite float as `null`).
    pub fn encode<T: Serialize>(self, value: &T) -> Vec<u8> {
        match self {
            Format::Bincode => encode(value),
            // Non-finite floats become `null` (JSON has no NaN); nothing else fails.
            Format::Json => serde_json::to_vec(value).expect("serde values encode as JSON"),
        }
    }

    /// Decodes `bytes` whole (trailing bytes, or anything after the JSON value but
    /// white space, are an error).
    pub fn decode<T: DeserializeOwned>(self, bytes: &[u8]) -> Result<T, DecodeError> {
        match self {
            Format::Bincode => decode(bytes),
            Format::Json => serde_json::from_slice(bytes).map_err(|e| DecodeError(format!("JSON: {e}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mode, PlanError, PlanReply, PlanRequest, Pose};

    #[test]
    fn json_is_serdes_form_and_round_trips() {
        let mut r = PlanRequest::new(
            "stick",
            Pose::IDENTITY,
            Pose { p: [0.1, 0.2, 0.3], ..Pose::IDENTITY },
            Mode::DroopOnly,
        );
        r.options.verify = true;
        let bytes = Format::Json.encode(&r);
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(v["mode"], "DroopOnly");
        assert_eq!(v["goal"]["p"][2], 0.3);
        assert_eq!(v["options"]["verify"], true);
        assert_eq!(Format::Json.decode::<PlanRequest>(&bytes).unwrap(), r);
        let e: PlanReply = Err(PlanError::NoPath(Mode::Combined, "why".into()));
        let text = String::from_utf8(Format::Json.encode(&e)).unwrap();
        assert_eq!(text, r#"{"Err":{"NoPath":["Combined","why"]}}"#);
        assert!(Format::Json.decode::<PlanRequest>(b"{} x").is_err());
    }

    #[test]
    fn a_json_request_may_leave_out_what_has_a_default() {
        let r: PlanRequest = Format::Json
            .decode(br#"{"version": 3, "object": "stick", "goal": {"p": [0.3, 0, 0.05], "q": [1, 0, 0, 0]}}"#)
            .unwrap();
        assert_eq!(r.mode, Mode::Combined);
        assert_eq!(r.options, crate::PlanOptions::default());
        assert_eq!(r.start, Pose::IDENTITY);
        assert_eq!(r.deadline_ms, 10_000);
        let missing = Format::Json.decode::<PlanRequest>(br#"{"object": "stick"}"#).unwrap_err();
        assert!(missing.0.contains("version"), "{missing}");
    }
}
