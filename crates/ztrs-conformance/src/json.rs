//! Parsing case files (read as text by `ztrs_scene::files::read_text`, plain or gzipped): typed JSON
//! parsing whose errors name the JSON path of the offending value, and the top-level `format` probe.

use crate::{Error, Result};
use serde::Deserialize;
use serde::de::{self, DeserializeOwned, IgnoredAny, MapAccess, Visitor};
use std::fmt;
use std::path::Path;

/// Parses `text` (the contents of `path`) as a `T`.
///
/// # Errors
/// [`Error::Json`] with line, column and the JSON path of the value the parser stopped at.
pub(crate) fn parse<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    serde_json::from_str(text).map_err(|e| json_error(text, path, &e))
}

/// The [`Error::Json`] of a serde_json error in `text`. serde_json calls an element beyond a
/// fixed-length array's end "trailing characters"; that one is said in words and named by its array.
pub(crate) fn json_error(text: &str, path: &Path, e: &serde_json::Error) -> Error {
    let mut field = json_path_at(text, e.line(), e.column());
    let mut message = e.to_string();
    if message.starts_with("trailing characters")
        && let Some(open) = field.rfind('[').filter(|_| field.ends_with(']'))
        && let Ok(index) = field[open + 1..field.len() - 1].parse::<usize>()
    {
        message = format!(
            "the array has more than {index} elements, its fixed length: element {index} is one \
             too many"
        );
        field.truncate(open);
    }
    Error::Json {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        field,
        message,
    }
}

/// One open container while scanning.
enum Frame {
    /// An object, with the last key read and whether the next string is a key.
    Object {
        key: Option<String>,
        expect_key: bool,
    },
    /// An array, with the index of the current element.
    Array { index: usize },
}

/// The JSON path (`$`, `$.agents[3].frames`, ...) of the value open at 1-based `line` and `column` of
/// `text`: the containers entered and not yet left before that position. serde_json reports a missing key
/// after the closing brace of its object, so there the path is that object's; a value refused after it was
/// read whole (a proposal that is neither form) is reported where the parser stopped, which can be the
/// next element.
pub(crate) fn json_path_at(text: &str, line: usize, column: usize) -> String {
    let bytes = text.as_bytes();
    // Byte offset of the position (serde_json counts columns in bytes).
    let mut offset = 0usize;
    let mut current_line = 1usize;
    while current_line < line && offset < bytes.len() {
        if bytes[offset] == b'\n' {
            current_line += 1;
        }
        offset += 1;
    }
    let end = offset.saturating_add(column).min(bytes.len());

    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0usize;
    while i < end {
        match bytes[i] {
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    if bytes[i] == b'\\' {
                        i += 1;
                    }
                    i += 1;
                }
                if let Some(Frame::Object { key, expect_key }) = stack.last_mut()
                    && *expect_key
                {
                    let stop = i.min(bytes.len());
                    *key = Some(String::from_utf8_lossy(&bytes[start..stop]).into_owned());
                    *expect_key = false;
                }
            }
            b'{' => stack.push(Frame::Object {
                key: None,
                expect_key: true,
            }),
            b'[' => stack.push(Frame::Array { index: 0 }),
            b'}' | b']' => {
                let _ = stack.pop();
            }
            b',' => match stack.last_mut() {
                Some(Frame::Object { expect_key, .. }) => *expect_key = true,
                Some(Frame::Array { index }) => *index += 1,
                None => {}
            },
            _ => {}
        }
        i += 1;
    }
    let mut out = String::from("$");
    for frame in &stack {
        match frame {
            Frame::Object { key: Some(k), .. } => {
                out.push('.');
                out.push_str(k);
            }
            Frame::Object { key: None, .. } => {}
            Frame::Array { index } => out.push_str(&format!("[{index}]")),
        }
    }
    out
}

/// The top-level `format` key of a JSON object, read without building the rest of the document.
struct FormatProbe(Option<String>);

impl<'de> Deserialize<'de> for FormatProbe {
    fn deserialize<D: de::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct ProbeVisitor;
        impl<'de> Visitor<'de> for ProbeVisitor {
            type Value = FormatProbe;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a JSON object (a conformance case)")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<FormatProbe, A::Error> {
                let mut format: Option<String> = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key == "format" {
                        if format.is_some() {
                            return Err(de::Error::duplicate_field("format"));
                        }
                        format = Some(map.next_value()?);
                    } else {
                        let _: IgnoredAny = map.next_value()?;
                    }
                }
                Ok(FormatProbe(format))
            }
        }
        deserializer.deserialize_map(ProbeVisitor)
    }
}

/// The top-level `format` of a JSON document, `None` if it has no such key.
///
/// # Errors
/// [`Error::Json`] if the text is not a JSON object.
pub(crate) fn probe_format(text: &str, path: &Path) -> Result<Option<String>> {
    serde_json::from_str::<FormatProbe>(text)
        .map(|probe| probe.0)
        .map_err(|e| json_error(text, path, &e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::json_path_at;

    #[test]
    fn paths_follow_keys_and_indices() {
        let text = "{\"a\": {\"b\": [1, 2, {\"c\": \"x,{\"}]}, \"d\": 4}";
        let at = |needle: &str| json_path_at(text, 1, text.find(needle).unwrap() + needle.len());
        assert_eq!(at("[1"), "$.a.b[0]");
        assert_eq!(at("2"), "$.a.b[1]");
        assert_eq!(at("\"x,{\""), "$.a.b[2].c");
        assert_eq!(at("\"d\": 4"), "$.d");
        assert_eq!(json_path_at(text, 1, 0), "$");
        let lines = "{\n  \"k\": [\n    1,\n    true\n  ]\n}";
        assert_eq!(json_path_at(lines, 4, 8), "$.k[1]");
    }
}
