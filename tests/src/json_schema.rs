//! A small JSON Schema validator, independent of the `schemars` that writes the
//! schemas: types, `const`, `enum`, `minimum`, required and unexpected
//! properties, items, `prefixItems`, item counts, `$ref` into `$defs`, `oneOf`
//! (exactly one) and `anyOf` (at least one). Enough for the schemas of
//! `proto/schema/`, and an unsupported `$ref` is an error, never a pass.

use serde_json::Value;

/// The checked-in schema `file` of `proto/schema/`.
pub fn load(file: &str) -> Value {
    let path = crate::workspace().join("proto/schema").join(file);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// Whether `v` is an instance of the schema document `root`.
pub fn check(v: &Value, root: &Value) -> Result<(), String> {
    valid(v, root, root)
}

/// Whether `v` is an instance of `schema`, a part of the document `root`.
fn valid(v: &Value, schema: &Value, root: &Value) -> Result<(), String> {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        let name = r.strip_prefix("#/$defs/").ok_or_else(|| format!("unsupported $ref {r}"))?;
        return valid(v, &root["$defs"][name], root);
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(options) = schema.get(key).and_then(Value::as_array) {
            let ok = options.iter().filter(|s| valid(v, s, root).is_ok()).count();
            if (key == "oneOf" && ok != 1) || ok == 0 {
                return Err(format!("{key}: {ok} of {} options match {v}", options.len()));
            }
        }
    }
    if let Some(c) = schema.get("const")
        && c != v
    {
        return Err(format!("{v} is not {c}"));
    }
    if let Some(e) = schema.get("enum").and_then(Value::as_array)
        && !e.contains(v)
    {
        return Err(format!("{v} not in {e:?}"));
    }
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            _ => vec![],
        };
        let is = |t: &str| match t {
            "null" => v.is_null(),
            "boolean" => v.is_boolean(),
            "integer" => v.is_i64() || v.is_u64(),
            "number" => v.is_number(),
            "string" => v.is_string(),
            "array" => v.is_array(),
            "object" => v.is_object(),
            _ => false,
        };
        if !types.iter().any(|t| is(t)) {
            return Err(format!("{v} is not of type {t}"));
        }
    }
    if let (Some(min), Some(n)) = (schema.get("minimum").and_then(Value::as_f64), v.as_f64())
        && n < min
    {
        return Err(format!("{n} < minimum {min}"));
    }
    if let Some(o) = v.as_object() {
        for r in schema.get("required").and_then(Value::as_array).into_iter().flatten() {
            if !o.contains_key(r.as_str().unwrap()) {
                return Err(format!("missing required {r}"));
            }
        }
        let props = schema.get("properties").and_then(Value::as_object);
        for (k, x) in o {
            match props.and_then(|p| p.get(k)) {
                Some(s) => valid(x, s, root).map_err(|e| format!(".{k}: {e}"))?,
                None if schema.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    return Err(format!("unexpected property {k}"));
                }
                None => {}
            }
        }
    }
    if let Some(a) = v.as_array() {
        if let Some(items) = schema.get("items") {
            for (i, x) in a.iter().enumerate() {
                valid(x, items, root).map_err(|e| format!("[{i}]: {e}"))?;
            }
        }
        if let Some(prefix) = schema.get("prefixItems").and_then(Value::as_array) {
            for (i, (x, s)) in a.iter().zip(prefix).enumerate() {
                valid(x, s, root).map_err(|e| format!("[{i}]: {e}"))?;
            }
        }
        if let Some(n) = schema.get("minItems").and_then(Value::as_u64)
            && (a.len() as u64) < n
        {
            return Err(format!("{} items < {n}", a.len()));
        }
        if let Some(n) = schema.get("maxItems").and_then(Value::as_u64)
            && (a.len() as u64) > n
        {
            return Err(format!("{} items > {n}", a.len()));
        }
    }
    Ok(())
}
