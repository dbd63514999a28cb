//! The mutations: numbers replaced by extremes, elements deleted, duplicated or emptied (CommonRoad
//! XML), arrays emptied, shortened or grown and keys deleted (conformance JSON), bits flipped, files
//! cut and words overwritten with extreme values (binary files). Every operation takes its place
//! modulo the number of places, so any `Mutation` applies to any file; one that finds no place leaves
//! the input as it was.

use serde_json::Value;

/// One mutation: `op` picks the operation (modulo 4), `at` the place, `value` the extreme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mutation {
    /// The operation, modulo 4 (its meaning depends on the kind of file).
    pub op: u8,
    /// The place, modulo the number of places of that operation.
    pub at: u64,
    /// The extreme value, modulo the length of the list of extremes.
    pub value: u8,
}

/// Numbers written into text: the overflowing, the tiny, the negative, the non-numbers and nothing.
const TEXT_EXTREMES: [&str; 16] = [
    "1e300",
    "-1e300",
    "1e200",
    "1e9",
    "-1e9",
    "1e20",
    "0",
    "-0",
    "1e-300",
    "NaN",
    "inf",
    "-1",
    "2147483648",
    "18446744073709551616",
    "0.5",
    "",
];

/// Numbers written into JSON (no NaN there: a string stands in for it, a type error).
fn json_extreme(value: u8) -> Value {
    const NUMBERS: [f64; 13] = [
        1e300,
        -1e300,
        1e200,
        1e9,
        -1e9,
        1e20,
        0.0,
        -0.0,
        1e-300,
        -1.0,
        2147483648.0,
        1.8e19,
        0.5,
    ];
    match NUMBERS.get(usize::from(value) % (NUMBERS.len() + 2)) {
        Some(&x) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
        None if value.is_multiple_of(2) => Value::String("NaN".into()),
        None => Value::Null,
    }
}

/// Little-endian words written into binary files.
const BINARY_EXTREMES: [u64; 8] = [
    u64::MAX,
    0,
    0x7ff8_0000_0000_0000, // NaN
    0x7fef_ffff_ffff_ffff, // f64::MAX
    0x4415_af1d_78b5_8c40, // 1e20
    1 << 40,
    0x8000_0000_0000_0000,
    0x3ff0_0000_0000_0000, // 1.0
];

/// The byte ranges of the numbers in `text`: maximal runs of digits, `.`, `e`, `E`, `+`, `-` that start
/// with a digit, `-` or `.` after a character that is not a letter or digit, and hold a digit.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit() || b[i] == b'-' || b[i] == b'.')
            && (i == 0 || !b[i - 1].is_ascii_alphanumeric());
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < b.len() && (b[j].is_ascii_digit() || b".eE+-".contains(&b[j])) {
            j += 1;
        }
        if b[i..j].iter().any(u8::is_ascii_digit) {
            spans.push((i, j));
        }
        i = j;
    }
    spans
}

/// Applies `m` to CommonRoad XML `text`: 0 a number → an extreme; 1 delete, 2 duplicate, 3 empty an
/// element (not the root).
pub fn xml(text: &str, m: Mutation) -> String {
    if m.op.is_multiple_of(4) {
        let spans = number_spans(text);
        if spans.is_empty() {
            return text.to_string();
        }
        let (s, e) = spans[(m.at % spans.len() as u64) as usize];
        let value = TEXT_EXTREMES[usize::from(m.value) % TEXT_EXTREMES.len()];
        return format!("{}{value}{}", &text[..s], &text[e..]);
    }
    let Ok(doc) = roxmltree::Document::parse(text) else {
        return text.to_string();
    };
    let root = doc.root_element();
    let ranges: Vec<std::ops::Range<usize>> = root
        .descendants()
        .filter(|n| n.is_element() && *n != root)
        .map(|n| n.range())
        .collect();
    if ranges.is_empty() {
        return text.to_string();
    }
    let r = ranges[(m.at % ranges.len() as u64) as usize].clone();
    match m.op % 4 {
        1 => format!("{}{}", &text[..r.start], &text[r.end..]),
        2 => format!("{}{}{}", &text[..r.end], &text[r.clone()], &text[r.end..]),
        _ => {
            let element = &text[r.clone()];
            match (element.find('>'), element.rfind("</")) {
                (Some(open), Some(close)) if open < close && !element[..open].ends_with('/') => {
                    format!(
                        "{}{}",
                        &text[..r.start + open + 1],
                        &text[r.start + close..]
                    )
                }
                _ => text.to_string(),
            }
        }
    }
}

/// Every JSON path (as pointers) to a number, and to an array or object, of `value`.
fn json_places(value: &Value, at: &str, numbers: &mut Vec<String>, lists: &mut Vec<String>) {
    match value {
        Value::Number(_) => numbers.push(at.to_string()),
        Value::Array(items) => {
            lists.push(at.to_string());
            for (i, v) in items.iter().enumerate() {
                json_places(v, &format!("{at}/{i}"), numbers, lists);
            }
        }
        Value::Object(map) => {
            lists.push(at.to_string());
            for (k, v) in map {
                let key = k.replace('~', "~0").replace('/', "~1");
                json_places(v, &format!("{at}/{key}"), numbers, lists);
            }
        }
        _ => {}
    }
}

/// Applies `m` to a JSON document: 0 a number → an extreme; 1 empty an array (or object); 2 repeat an
/// array's first element (or drop an object's first key); 3 drop an array's last element (or an
/// object's last key).
pub fn json(value: &mut Value, m: Mutation) {
    let (mut numbers, mut lists) = (Vec::new(), Vec::new());
    json_places(value, "", &mut numbers, &mut lists);
    let places = if m.op.is_multiple_of(4) {
        &numbers
    } else {
        &lists
    };
    if places.is_empty() {
        return;
    }
    let pointer = &places[(m.at % places.len() as u64) as usize];
    let Some(target) = value.pointer_mut(pointer) else {
        return;
    };
    match (m.op % 4, target) {
        (0, v) => *v = json_extreme(m.value),
        (1, Value::Array(items)) => items.clear(),
        (1, Value::Object(map)) => map.clear(),
        (2, Value::Array(items)) => {
            if let Some(first) = items.first().cloned() {
                items.push(first);
            }
        }
        (3, Value::Array(items)) => {
            let _ = items.pop();
        }
        (2 | 3, Value::Object(map)) => {
            let key = if m.op % 4 == 2 {
                map.keys().next().cloned()
            } else {
                map.keys().next_back().cloned()
            };
            if let Some(k) = key {
                let _ = map.remove(&k);
            }
        }
        _ => {}
    }
}

/// Applies `m` to the bytes of a binary file: 0 flip a bit; 1 cut the file; 2 and 3 overwrite eight
/// bytes with an extreme word (3 aligned to 8).
pub fn binary(bytes: &mut Vec<u8>, m: Mutation) {
    if bytes.is_empty() {
        return;
    }
    let n = bytes.len() as u64;
    match m.op % 4 {
        0 => {
            let at = (m.at % n) as usize;
            bytes[at] ^= 1 << (m.value % 8);
        }
        1 => bytes.truncate((m.at % n) as usize),
        op => {
            let mut at = (m.at % n) as usize;
            if op == 3 {
                at -= at % 8;
            }
            let word = BINARY_EXTREMES[usize::from(m.value) % BINARY_EXTREMES.len()].to_le_bytes();
            for (k, b) in word.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_found_and_replaced() {
        let text = r#"<a id="12"><x>-3.5e2</x><name>T-1</name></a>"#;
        let spans: Vec<&str> = number_spans(text)
            .iter()
            .map(|&(s, e)| &text[s..e])
            .collect();
        assert_eq!(spans, ["12", "-3.5e2", "1"]);
        let m = Mutation {
            op: 0,
            at: 1,
            value: 0,
        };
        assert_eq!(
            xml(text, m),
            r#"<a id="12"><x>1e300</x><name>T-1</name></a>"#
        );
    }

    #[test]
    fn elements_are_deleted_duplicated_and_emptied() {
        let text = "<r><a><b>1</b></a><c/></r>";
        let at = |op, at| Mutation { op, at, value: 0 };
        assert_eq!(xml(text, at(1, 1)), "<r><a></a><c/></r>");
        assert_eq!(xml(text, at(2, 2)), "<r><a><b>1</b></a><c/><c/></r>");
        assert_eq!(xml(text, at(3, 0)), "<r><a></a><c/></r>");
        assert_eq!(xml(text, at(3, 2)), text, "a self-closing element stays");
    }

    #[test]
    fn json_and_binary_mutations_apply() {
        let mut v: Value = serde_json::json!({"a": [1, 2], "b": {"c": 3}});
        json(
            &mut v,
            Mutation {
                op: 1,
                at: 1,
                value: 0,
            },
        );
        assert_eq!(v, serde_json::json!({"a": [], "b": {"c": 3}}));
        let mut b = vec![0u8; 16];
        binary(
            &mut b,
            Mutation {
                op: 3,
                at: 11,
                value: 0,
            },
        );
        assert_eq!(&b[8..], &[0xff; 8]);
        binary(
            &mut b,
            Mutation {
                op: 1,
                at: 5,
                value: 0,
            },
        );
        assert_eq!(b.len(), 5);
    }
}
