//! bincode's errors in words.
//!
//! bincode 2 prints its errors through their Debug form (`Io { inner: Error { kind:
//! UnexpectedEof, … } }`), which no user should see. Every message that reports a
//! failed decode or encode of a swarmshow file (plan, show, log) or bridge message
//! says what went wrong through [`describe_decode`] or [`describe_encode`].

use bincode::error::{AllowedEnumVariants, DecodeError, EncodeError};

/// What is wrong with bytes bincode could not decode, in words: the file ends early,
/// a length over the limit, an invalid value of some type, and so on.
pub fn describe_decode(e: &DecodeError) -> String {
    match e {
        DecodeError::UnexpectedEnd { additional } => {
            format!("the data ends early (truncated): {additional} more byte(s) were needed")
        }
        DecodeError::Io { inner, .. } if inner.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the file ends early (truncated)".into()
        }
        DecodeError::Io { inner, .. } => format!("cannot read: {inner}"),
        DecodeError::LimitExceeded => {
            "a length in the data exceeds the decoder's limit (damaged length prefix)".into()
        }
        DecodeError::InvalidIntegerType { .. } => {
            "an integer is encoded with an invalid width (damaged)".into()
        }
        DecodeError::NonZeroTypeIsZero { .. } => {
            "a value that must not be zero is zero (damaged)".into()
        }
        DecodeError::UnexpectedVariant {
            type_name,
            allowed,
            found,
        } => {
            let allowed = match allowed {
                AllowedEnumVariants::Range { min, max } => format!("{min} to {max}"),
                AllowedEnumVariants::Allowed(list) => list
                    .iter()
                    .map(u32::to_string)
                    .collect::<Vec<_>>()
                    .join(", "),
                _ => "another value".into(),
            };
            format!(
                "invalid value for an enum: variant {found} of {}, allowed {allowed} (damaged)",
                short_type(type_name)
            )
        }
        DecodeError::Utf8 { .. } => "a text field is not valid UTF-8 (damaged)".into(),
        DecodeError::InvalidCharEncoding(_) => "invalid value for a character (damaged)".into(),
        DecodeError::InvalidBooleanValue(v) => {
            format!("invalid value for a boolean: {v}, allowed 0 or 1 (damaged)")
        }
        DecodeError::ArrayLengthMismatch { required, found } => {
            format!("an array has {found} elements where {required} are required (damaged)")
        }
        DecodeError::OutsideUsizeRange(v) => {
            format!("a length of {v} does not fit this machine's address space (damaged)")
        }
        DecodeError::EmptyEnum { type_name } => {
            format!(
                "a value of the empty type {} (damaged)",
                short_type(type_name)
            )
        }
        // (A time point that does not decode falls to the last arm: the core names no
        // wall-clock type, docs/design.md §5, and none of our formats holds one.)
        DecodeError::InvalidDuration { .. } => "invalid value for a duration (damaged)".into(),
        DecodeError::CStringNulError { position } => {
            format!("a text field holds a NUL byte at {position} (damaged)")
        }
        DecodeError::Other(m) => format!("invalid data: {m}"),
        DecodeError::OtherString(m) => format!("invalid data: {m}"),
        // serde's own refusals: the data is not of the shape this build reads.
        DecodeError::Serde(_) => "the data is not of the layout this build reads".into(),
        _ => "the data does not decode (damaged or of another layout)".into(),
    }
}

/// Why bincode could not encode a value, in words.
pub fn describe_encode(e: &EncodeError) -> String {
    match e {
        EncodeError::UnexpectedEnd => "the output buffer is full".into(),
        EncodeError::Io { inner, .. } => format!("cannot write: {inner}"),
        EncodeError::Other(m) => m.to_string(),
        EncodeError::OtherString(m) => m.clone(),
        _ => "a value cannot be encoded (a program error)".into(),
    }
}

/// `a::b::Type` as `Type`.
fn short_type(name: &str) -> &str {
    name.rsplit("::").next().unwrap_or(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode_err(bytes: &[u8]) -> DecodeError {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        enum E {
            A(u64),
            B(bool),
            C(String),
        }
        bincode::serde::decode_from_slice::<E, _>(bytes, bincode::config::standard())
            .expect_err("does not decode")
    }

    #[test]
    fn every_decode_error_is_said_in_words_without_debug_text() {
        let cases = [
            (decode_err(&[0]), "truncated"),
            (decode_err(&[7]), "invalid value"),
            (decode_err(&[1, 9]), "invalid value for a boolean"),
            (decode_err(&[2, 2, 0xff, 0xfe]), "UTF-8"),
        ];
        for (e, want) in cases {
            let text = describe_decode(&e);
            assert!(text.contains(want), "{e:?} gave {text}");
            assert!(!text.contains('{') && !text.contains("kind:"), "{text}");
        }
        let mut long = vec![20u8];
        long.extend([0u8; 20]);
        let limited = bincode::serde::decode_from_slice::<Vec<u8>, _>(
            &long,
            bincode::config::standard().with_limit::<16>(),
        )
        .expect_err("over the limit");
        assert!(describe_decode(&limited).contains("exceeds"), "{limited:?}");
        let io = DecodeError::Io {
            inner: std::io::Error::from(std::io::ErrorKind::UnexpectedEof),
            additional: 4,
        };
        assert_eq!(describe_decode(&io), "the file ends early (truncated)");
    }
}
