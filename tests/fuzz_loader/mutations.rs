//! The fuzzer's mutations: edits of a glTF document's JSON (nasty numbers,
//! wrong types, dangling and huge indices at the keys the loader trusts) and
//! byte-level damage of a GLB container.

use proptest::prelude::*;
use serde_json::Value;

/// Numbers that break things: overflow of u32/usize/f32, negatives,
/// fractions where integers belong, denormals.
pub(crate) const NASTY_NUMBERS: &[f64] = &[
    0.0,
    -0.0,
    -1.0,
    1.0,
    2.0,
    3.0,
    0.5,
    -0.5,
    255.0,
    65535.0,
    65536.0,
    2147483647.0,
    2147483648.0,
    4294967295.0,
    4294967296.0,
    9007199254740993.0,
    1.8446744073709552e19,
    -9.2e18,
    1e39,
    -1e39,
    1e308,
    -1e308,
    1e-45,
    1e-310,
    3.4028235e38,
    5126.0,
    5123.0,
    5121.0,
    5125.0,
    5120.0,
    5122.0,
];

/// Keys worth adding where they do not belong.
pub(crate) const KEYS: &[&str] = &[
    "bufferView",
    "byteOffset",
    "byteStride",
    "byteLength",
    "count",
    "indices",
    "sparse",
    "mode",
    "material",
    "mesh",
    "children",
    "camera",
    "matrix",
    "rotation",
    "scale",
    "translation",
    "source",
    "sampler",
    "index",
    "texCoord",
    "uri",
    "extensionsRequired",
    "extensions",
    "minVersion",
    "normalized",
    "min",
    "max",
    "skin",
    "weights",
    "extras",
];

#[derive(Clone, Debug)]
pub(crate) enum Op {
    /// Replace a number with a nasty one.
    Number(usize, usize),
    /// Replace an integer with a small integer (a plausible but wrong index).
    SmallInt(usize, u8),
    /// Remove one key of an object.
    DeleteKey(usize, usize),
    /// Replace a value with one of another JSON type.
    ChangeType(usize, u8),
    /// Duplicate one element of an array.
    Duplicate(usize, usize),
    /// Rotate or reverse an array.
    Shuffle(usize, usize, bool),
    /// Cut an array to its first n elements.
    TruncateArray(usize, usize),
    /// Cut a string to its first n bytes (data URIs, versions, names).
    TruncateString(usize, usize),
    /// Add a key from [`KEYS`] to an object, with a nasty value.
    AddKey(usize, usize, usize),
    /// Copy one node's value over another's (wrong shapes in right places).
    Transplant(usize, usize),
}

pub(crate) fn op() -> impl Strategy<Value = Op> {
    let n = 0usize..100_000;
    prop_oneof![
        3 => (n.clone(), 0..NASTY_NUMBERS.len()).prop_map(|(a, b)| Op::Number(a, b)),
        3 => (n.clone(), 0u8..8).prop_map(|(a, b)| Op::SmallInt(a, b)),
        2 => (n.clone(), 0usize..32).prop_map(|(a, b)| Op::DeleteKey(a, b)),
        2 => (n.clone(), 0u8..6).prop_map(|(a, b)| Op::ChangeType(a, b)),
        1 => (n.clone(), 0usize..64).prop_map(|(a, b)| Op::Duplicate(a, b)),
        1 => (n.clone(), 0usize..64, any::<bool>()).prop_map(|(a, b, c)| Op::Shuffle(a, b, c)),
        1 => (n.clone(), 0usize..4).prop_map(|(a, b)| Op::TruncateArray(a, b)),
        1 => (n.clone(), 0usize..4096).prop_map(|(a, b)| Op::TruncateString(a, b)),
        2 => (n.clone(), 0..KEYS.len(), 0..NASTY_NUMBERS.len()).prop_map(|(a, b, c)| Op::AddKey(a, b, c)),
        1 => (n.clone(), n).prop_map(|(a, b)| Op::Transplant(a, b)),
    ]
}

/// JSON pointers of every value in `v`, depth first. Long numeric arrays
/// (matrices, min/max, data) contribute their first few elements only, so
/// mutations spread over the structure rather than over one big array.
pub(crate) fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate().take(if a.iter().all(Value::is_number) { 4 } else { 64 }) {
                pointers(x, format!("{at}/{i}"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                pointers(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

pub(crate) fn number(x: f64) -> Value {
    if x.fract() == 0.0 && x.abs() < 9.0e15 {
        if x < 0.0 { Value::from(x as i64) } else { Value::from(x as u64) }
    } else if x >= 1.8e19 {
        Value::from(u64::MAX)
    } else {
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    }
}

/// The `i`-th (modulo) pointer whose value satisfies `keep`.
pub(crate) fn select(doc: &Value, ptrs: &[String], i: usize, keep: impl Fn(&Value) -> bool) -> Option<String> {
    let matching: Vec<&String> = ptrs.iter().filter(|p| doc.pointer(p).is_some_and(&keep)).collect();
    if matching.is_empty() { None } else { Some(matching[i % matching.len()].clone()) }
}

pub(crate) fn apply(doc: &mut Value, op: &Op) {
    let mut ptrs = Vec::new();
    pointers(doc, String::new(), &mut ptrs);
    let any = |_: &Value| true;
    let (sel, keep): (usize, &dyn Fn(&Value) -> bool) = match *op {
        Op::Number(i, _) => (i, &Value::is_number),
        Op::ChangeType(i, _) | Op::Transplant(_, i) => (i, &any),
        Op::SmallInt(i, _) => (i, &Value::is_u64),
        Op::DeleteKey(i, _) | Op::AddKey(i, _, _) => (i, &Value::is_object),
        Op::Duplicate(i, _) | Op::Shuffle(i, _, _) | Op::TruncateArray(i, _) => {
            (i, &|v: &Value| v.as_array().is_some_and(|a| !a.is_empty()))
        }
        Op::TruncateString(i, _) => (i, &Value::is_string),
    };
    let Some(ptr) = select(doc, &ptrs, sel, keep) else { return };
    let from = match *op {
        Op::Transplant(a, _) => doc.pointer(&ptrs[a % ptrs.len()]).cloned(),
        _ => None,
    };
    let Some(v) = doc.pointer_mut(&ptr) else { return };
    match (op, v) {
        (&Op::Number(_, k), v) => *v = number(NASTY_NUMBERS[k]),
        (&Op::SmallInt(_, k), v) => *v = Value::from(k),
        (&Op::DeleteKey(_, k), Value::Object(o)) => {
            if let Some(key) = o.keys().nth(k % o.len().max(1)).cloned() {
                o.remove(&key);
            }
        }
        (&Op::ChangeType(_, t), v) => {
            *v = match t {
                0 => Value::Null,
                1 => Value::Bool(true),
                2 => Value::String("x".into()),
                3 => Value::Array(vec![]),
                4 => Value::Object(Default::default()),
                _ => Value::Array(vec![v.clone(), v.clone()]),
            }
        }
        (&Op::Duplicate(_, k), Value::Array(a)) => {
            let x = a[k % a.len()].clone();
            a.insert(k % (a.len() + 1), x);
        }
        (&Op::Shuffle(_, _, true), Value::Array(a)) => a.reverse(),
        (&Op::Shuffle(_, k, false), Value::Array(a)) => {
            let n = a.len();
            a.rotate_left(k % n);
        }
        (&Op::TruncateArray(_, k), Value::Array(a)) => a.truncate(k),
        (&Op::TruncateString(_, n), Value::String(s)) => {
            // Data URIs are long: cut them near the end too, where a short
            // buffer or a broken PNG results rather than an empty string.
            let mut keep = if s.len() > 64 && n % 2 == 0 { s.len().saturating_sub(n) } else { n.min(s.len()) };
            while !s.is_char_boundary(keep) {
                keep -= 1;
            }
            s.truncate(keep);
        }
        (&Op::AddKey(_, k, x), Value::Object(o)) => {
            let value = match KEYS[k] {
                "extensionsRequired" => serde_json::json!(["KHR_materials_emissive_strength"]),
                "children" | "min" | "max" => serde_json::json!([number(NASTY_NUMBERS[x])]),
                "sparse" => serde_json::json!({"count": number(NASTY_NUMBERS[x]),
                    "indices": {"bufferView": 0, "componentType": 5123},
                    "values": {"bufferView": 0}}),
                "uri" => Value::String(["data:,", "data:application/octet-stream;base64,AAAA", ".", "%zz", "/dev/null"][x % 5].into()),
                // A reflection probe (node extras), with one nasty corner.
                "extras" => serde_json::json!({"refllab": {"probe": {
                    "box_min": [-1.0, number(NASTY_NUMBERS[x]), -1.0],
                    "box_max": [1.0, 1.0, number(NASTY_NUMBERS[(x * 7) % NASTY_NUMBERS.len()])],
                    "size": number(NASTY_NUMBERS[(x * 3) % NASTY_NUMBERS.len()])}}}),
                _ => number(NASTY_NUMBERS[x]),
            };
            o.insert(KEYS[k].into(), value);
        }
        (Op::Transplant(..), v) => {
            if let Some(from) = from {
                *v = from;
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
pub(crate) enum ByteOp {
    /// Cut the file at this many bytes (modulo its length + 1).
    Truncate(usize),
    /// Flip bit `b` of byte `at`.
    Flip(usize, u8),
    /// Overwrite the aligned u32 at `at` (header and chunk lengths live on
    /// 4-byte boundaries) with a nasty value.
    Word(usize, u32),
    /// Remove `n` bytes at `at`.
    Delete(usize, usize),
    /// Insert `n` zero bytes at `at`.
    Insert(usize, usize),
}

pub(crate) fn byte_op() -> impl Strategy<Value = ByteOp> {
    let at = any::<usize>();
    let word =
        prop_oneof![Just(0u32), Just(1), Just(7), Just(12), Just(20), Just(0x7fff_ffff), Just(u32::MAX), Just(0x4E4F_534A), any::<u32>()];
    prop_oneof![
        1 => at.prop_map(ByteOp::Truncate),
        5 => (at, 0u8..8).prop_map(|(a, b)| ByteOp::Flip(a, b)),
        3 => (at, word).prop_map(|(a, w)| ByteOp::Word(a, w)),
        1 => (at, 1usize..64).prop_map(|(a, n)| ByteOp::Delete(a, n)),
        1 => (at, 1usize..64).prop_map(|(a, n)| ByteOp::Insert(a, n)),
    ]
}

/// Apply a byte op. A quarter of the positions land in the first 64 bytes
/// (header, chunk headers, start of the JSON), where a flip matters most.
pub(crate) fn apply_bytes(b: &mut Vec<u8>, op: &ByteOp) {
    let pos = |at: usize, len: usize| {
        if len == 0 {
            0
        } else if at % 4 == 0 {
            (at / 4) % len.min(64)
        } else {
            (at / 4) % len
        }
    };
    match *op {
        ByteOp::Truncate(at) => {
            let n = at % (b.len() + 1);
            b.truncate(n);
        }
        ByteOp::Flip(at, bit) => {
            if !b.is_empty() {
                let p = pos(at, b.len());
                b[p] ^= 1 << bit;
            }
        }
        ByteOp::Word(at, w) => {
            if b.len() >= 4 {
                let p = pos(at, b.len() - 3) & !3;
                b[p..p + 4].copy_from_slice(&w.to_le_bytes());
            }
        }
        ByteOp::Delete(at, n) => {
            if !b.is_empty() {
                let p = pos(at, b.len());
                let end = (p + n).min(b.len());
                b.drain(p..end);
            }
        }
        ByteOp::Insert(at, n) => {
            let p = pos(at, b.len() + 1);
            b.splice(p..p, std::iter::repeat_n(0u8, n));
        }
    }
}
