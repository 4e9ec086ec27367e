//! [`Name`]: a pass, kind or resource name as the IR keeps it.
//!
//! Validation copies every name of the description into the [`crate::Graph`]. As `String`s
//! that was an allocation (and a free) per name, a sixth of validation on a 200-pass frame.
//! Names are short identifiers, so a `Name` is a [`CompactString`]: up to 24 bytes in place,
//! only longer ones on the heap, and it reads as a `&str`.

pub use compact_str::CompactString as Name;
