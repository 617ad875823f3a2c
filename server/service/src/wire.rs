//! The format of one query and its answer: bincode by default; JSON when the
//! query's payload is marked `application/json` (its Zenoh encoding) or its
//! selector carries `format=json` (the way for a query with no payload, such as
//! the objects listing). The answer comes in the format it was asked in, a JSON
//! one with the encoding `application/json`, typed errors included; a request
//! that does not decode in its format is `InvalidRequest` in that format.

use repose_proto::codec::Format;
use serde::Serialize;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::query::Query;

/// The format `q` asks in.
pub fn format_of(q: &Query) -> Format {
    let (name, value) = Format::JSON_PARAMETER;
    let by_parameter = q.parameters().get(name) == Some(value);
    let by_encoding = q.encoding().is_some_and(|e| *e == Encoding::APPLICATION_JSON);
    if by_parameter || by_encoding { Format::Json } else { Format::Bincode }
}

/// Answers `q` with `value` under `key`, in `format`.
pub async fn reply<K, T: Serialize>(q: &Query, key: K, format: Format, value: &T)
where
    K: TryInto<zenoh::key_expr::KeyExpr<'static>>,
    K::Error: Into<zenoh::Error>,
{
    let _ = answer(q, key, format, value).await;
}

/// [`reply`] from a thread that may block (a worker): sent before it returns.
pub fn reply_now<K, T: Serialize>(q: &Query, key: K, format: Format, value: &T)
where
    K: TryInto<zenoh::key_expr::KeyExpr<'static>>,
    K::Error: Into<zenoh::Error>,
{
    let _ = answer(q, key, format, value).wait();
}

/// The reply to `q`, encoded and marked with its format, still to be sent.
fn answer<'q, K, T: Serialize>(
    q: &'q Query,
    key: K,
    format: Format,
    value: &T,
) -> zenoh::query::ReplyBuilder<'q, 'static, zenoh::query::ReplyBuilderPut>
where
    K: TryInto<zenoh::key_expr::KeyExpr<'static>>,
    K::Error: Into<zenoh::Error>,
{
    let answer = q.reply(key, format.encode(value));
    match format {
        Format::Json => answer.encoding(Encoding::APPLICATION_JSON),
        Format::Bincode => answer,
    }
}
