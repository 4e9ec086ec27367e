//! [`Name`]: a pass, kind or resource name as the IR keeps it.
//!
//! Validation copies every name of the description into the [`crate::Graph`]. As `String`s
//! that was an allocation (and a free) per name, a sixth of validation on a 200-pass frame.
//! Names are short identifiers, so a `Name` keeps up to [`INLINE`] bytes in place and puts
//! only longer ones on the heap. It reads as a `&str` (`Deref`, `Display`, comparisons with
//! `str` and `String`); `Debug` prints what a `String` would.

use std::borrow::Borrow;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::ops::Deref;

/// Longest name kept in place: a `Name` is 24 bytes, like a `String`.
pub const INLINE: usize = 22;

#[derive(Clone)]
pub struct Name(Repr);

#[derive(Clone)]
enum Repr {
    Inline { len: u8, bytes: [u8; INLINE] },
    Heap(Box<str>),
}

impl Name {
    /// The empty name, to be overwritten in place by [`Name::set`].
    pub const EMPTY: Name = Name(Repr::Inline {
        len: 0,
        bytes: [0; INLINE],
    });

    pub fn new(text: &str) -> Name {
        let mut name = Name::EMPTY;
        name.set(text);
        name
    }

    /// Makes this name `text`, writing an inline name's bytes where this name lies. A name
    /// built elsewhere and then moved into a larger struct stalls the move: its loads span
    /// several of the stores that just wrote the bytes, and store forwarding fails across
    /// them. Validation therefore pushes each struct with [`Name::EMPTY`] and sets its names
    /// in place.
    pub fn set(&mut self, text: &str) {
        let Repr::Inline { len, bytes } = &mut self.0 else {
            *self = Name::EMPTY;
            return self.set(text);
        };
        if text.len() > INLINE {
            *self = Name(Repr::Heap(text.into()));
            return;
        }
        // Read as words and written as words: a byte-wise copy (a call to `memcpy`) is
        // slower for these few bytes.
        let text_bytes = text.as_bytes();
        let word = |at: usize| load_padded(&text_bytes[at.min(text.len())..text.len().min(at + 8)]);
        bytes[..8].copy_from_slice(&word(0).to_le_bytes());
        bytes[8..16].copy_from_slice(&word(8).to_le_bytes());
        bytes[16..].copy_from_slice(&word(16).to_le_bytes()[..INLINE - 16]);
        *len = text.len() as u8;
    }

    pub fn as_str(&self) -> &str {
        match &self.0 {
            // The bytes are a whole `&str`, so this never fails; checking costs a few
            // instructions on a short name and keeps the type free of `unsafe`.
            Repr::Inline { len, bytes } => std::str::from_utf8(&bytes[..*len as usize])
                .expect("a Name holds the bytes of a str"),
            Repr::Heap(text) => text,
        }
    }
}

/// Up to eight bytes as a little-endian word, zero-padded, read with loads only (overlapping
/// ones for the odd lengths).
fn load_padded(bytes: &[u8]) -> u64 {
    let n = bytes.len();
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("four bytes"));
    match n {
        0 => 0,
        1..=3 => {
            bytes[0] as u64
                | (bytes[n / 2] as u64) << (8 * (n / 2))
                | (bytes[n - 1] as u64) << (8 * (n - 1))
        }
        4..=7 => u32_at(0) as u64 | (u32_at(n - 4) as u64) << (8 * (n - 4)),
        _ => u64::from_le_bytes(bytes[..8].try_into().expect("eight bytes")),
    }
}

impl Deref for Name {
    type Target = str;
    fn deref(&self) -> &str {
        self.as_str()
    }
}

impl AsRef<str> for Name {
    fn as_ref(&self) -> &str {
        self.as_str()
    }
}

impl Borrow<str> for Name {
    fn borrow(&self) -> &str {
        self.as_str()
    }
}

impl From<&str> for Name {
    fn from(text: &str) -> Name {
        Name::new(text)
    }
}

impl From<&Name> for String {
    fn from(name: &Name) -> String {
        name.as_str().to_string()
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self.as_str(), f)
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl PartialEq for Name {
    fn eq(&self, other: &Name) -> bool {
        self.as_str() == other.as_str()
    }
}

impl Eq for Name {}

impl PartialOrd for Name {
    fn partial_cmp(&self, other: &Name) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Name {
    fn cmp(&self, other: &Name) -> std::cmp::Ordering {
        self.as_str().cmp(other.as_str())
    }
}

/// Hashes as the `str` it holds, as `Borrow<str>` requires.
impl Hash for Name {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.as_str().hash(state)
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl PartialEq<String> for Name {
    fn eq(&self, other: &String) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<Name> for str {
    fn eq(&self, other: &Name) -> bool {
        self == other.as_str()
    }
}

impl PartialEq<Name> for &str {
    fn eq(&self, other: &Name) -> bool {
        *self == other.as_str()
    }
}

impl PartialEq<Name> for String {
    fn eq(&self, other: &Name) -> bool {
        self == other.as_str()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_and_long_names_read_back_and_compare_as_str() {
        let every_short_length = (0..=INLINE).map(|n| &"abcdefghijklmnopqrstuvwxyz"[..n]);
        for text in every_short_length.chain([
            "albedo",
            "exactly_twenty_two_byt",
            "a_name_longer_than_twenty_two_bytes",
        ]) {
            let name = Name::new(text);
            assert_eq!(name.as_str(), text);
            assert_eq!(name, text);
            assert_eq!(format!("{name}"), text);
            assert_eq!(format!("{name:?}"), format!("{text:?}"));
        }
        assert!(Name::new("a") < Name::new("b"));
        assert_eq!(std::mem::size_of::<Name>(), std::mem::size_of::<String>());
    }
}
