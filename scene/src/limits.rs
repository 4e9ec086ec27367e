//! The range of every count, list and number of the scene format, and the checks that hold a
//! scene to them. Each range follows from what the frame can use (docs/SCENE.md gives the why
//! of each; a test keeps that page and these constants in step).
//!
//! Counts and items ([`Checked`]) are checked twice, from one definition: while RON parses a
//! file (the `deserialize_with` functions here, so an error carries the line and column where
//! the value stands, and a list stops at the first element past its limit, before anything is
//! allocated for the rest), and by [`crate::procedural::build_scene`] ([`check_desc`] first),
//! for descriptions built in code. Numbers ([`check_number`]) are checked as they are parsed.

use serde::de::{Deserialize, Deserializer, Error as _, SeqAccess, Visitor};
use std::marker::PhantomData;

use crate::desc::{ProceduralDesc, SceneDesc, SceneError};

/// An inclusive range of a count, with the field it bounds and why it ends there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CountRange {
    pub field: &'static str,
    pub min: u32,
    pub max: u32,
    pub why: &'static str,
}

impl CountRange {
    pub fn check(&self, value: usize) -> Result<(), String> {
        if value < self.min as usize || value > self.max as usize {
            return Err(format!(
                "{} must be in {}..={} ({}), got {value}",
                self.field, self.min, self.max, self.why
            ));
        }
        Ok(())
    }
}

const fn up_to(field: &'static str, max: u32, why: &'static str) -> CountRange {
    CountRange {
        field,
        min: 0,
        max,
        why,
    }
}

// The cluster build's packed indices: 12 bits of light and decal, 8 of probe (crate::pack).
const LIGHT_INDEX: &str = "the cluster's 12-bit light index";
const DECAL_INDEX: &str = "the cluster's 12-bit decal index";
const PROBE_INDEX: &str = "the cluster's 8-bit probe index";

pub const ROOMS: CountRange = CountRange {
    field: "procedural.rooms",
    min: 1,
    max: 64,
    why: "2.5 km of level; its mesh, at most 262 boxes a room, stays under 17 MB",
};
pub const PROCEDURAL_LIGHTS: CountRange = up_to("procedural.lights", 4096, LIGHT_INDEX);
pub const PROJECTOR_PERCENT: CountRange = up_to(
    "procedural.projector_percent",
    100,
    "the share of the lights that are ceiling projectors",
);
pub const PROCEDURAL_DECALS: CountRange = up_to("procedural.decals", 4096, DECAL_INDEX);
pub const PROCEDURAL_PROBES: CountRange = up_to("procedural.probes", 256, PROBE_INDEX);
pub const MOVING_OBJECTS: CountRange = up_to(
    "procedural.moving_objects",
    256,
    "4 for each room of the largest level",
);
pub const PILLARS_PER_ROOM: CountRange = up_to(
    "procedural.pillars_per_room",
    48,
    "two rows of 1.2 m pillars along a 30 m room touch at 24 each",
);
pub const CRATES_PER_ROOM: CountRange = up_to(
    "procedural.crates_per_room",
    200,
    "the largest crates, 1.6 m square, cover the 20 x 26 m floor they stand on once",
);
pub const LIGHTS: CountRange = up_to("lights", 4096, LIGHT_INDEX);
pub const DECALS: CountRange = up_to("decals", 4096, DECAL_INDEX);
pub const PROBES: CountRange = up_to("probes", 256, PROBE_INDEX);
pub const EMITTERS: CountRange = up_to(
    "emitters",
    1024,
    "the particle passes derive and upload every particle of a frame on the CPU (at most 1024 x 256)",
);
pub const PARTICLES: CountRange = up_to(
    "an emitter's count",
    crate::effects::MAX_PARTICLES_PER_EMITTER,
    "one emitter's particles are at most 256 (fg_scene::MAX_PARTICLES_PER_EMITTER)",
);
pub const GLASS: CountRange = up_to("glass", 1024, "as many panes as emitters");
pub const KEYFRAMES: CountRange = up_to("camera_path", 4096, "an hour at one keyframe a second");

/// Every range, in the order docs/SCENE.md lists them.
pub const RANGES: [CountRange; 15] = [
    ROOMS,
    PROCEDURAL_LIGHTS,
    PROJECTOR_PERCENT,
    PROCEDURAL_DECALS,
    PROCEDURAL_PROBES,
    MOVING_OBJECTS,
    PILLARS_PER_ROOM,
    CRATES_PER_ROOM,
    KEYFRAMES,
    LIGHTS,
    DECALS,
    PROBES,
    EMITTERS,
    PARTICLES,
    GLASS,
];

/// The largest magnitude of any number of a scene (metres, seconds, colours alike): f32 steps
/// are 6 cm there, coarser than beyond would place a 0.5 m wall, and sums and products of such
/// numbers stay finite.
pub const MAX_MAGNITUDE: f32 = 1.0e6;

/// The largest scene file read: the longest lists at 200 bytes an item are 2 MB.
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// A number of the format: finite and within [`MAX_MAGNITUDE`].
pub fn check_number(value: f32) -> Result<(), String> {
    if !value.is_finite() {
        return Err(format!(
            "expected a finite number, found {value} (NaN, inf and literals beyond f32 range are rejected)"
        ));
    }
    if value.abs() > MAX_MAGNITUDE {
        return Err(format!(
            "expected a number within +-{MAX_MAGNITUDE:e}, found {value:e} (f32 cannot place geometry finer than 6 cm beyond)"
        ));
    }
    Ok(())
}

/// Every count of a procedural level in its range.
pub fn check_procedural(desc: &ProceduralDesc) -> Result<(), String> {
    for (range, value) in [
        (ROOMS, desc.rooms),
        (PROCEDURAL_LIGHTS, desc.lights),
        (PROJECTOR_PERCENT, desc.projector_percent),
        (PROCEDURAL_DECALS, desc.decals),
        (PROCEDURAL_PROBES, desc.probes),
        (MOVING_OBJECTS, desc.moving_objects),
        (PILLARS_PER_ROOM, desc.pillars_per_room),
        (CRATES_PER_ROOM, desc.crates_per_room),
    ] {
        range.check(value as usize)?;
    }
    Ok(())
}

/// The counts and list lengths of a description, before anything is built from it. Parsing
/// checks the same while it reads; this is for descriptions built in code (and overrides).
pub fn check_desc(desc: &SceneDesc) -> Result<(), SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        what: format!("scene '{}'", desc.name),
        message,
    };
    if let Some(procedural) = &desc.procedural {
        check_procedural(procedural).map_err(invalid)?;
    }
    for (range, length) in [
        (KEYFRAMES, desc.camera_path.len()),
        (LIGHTS, desc.lights.len()),
        (DECALS, desc.decals.len()),
        (PROBES, desc.probes.len()),
        (EMITTERS, desc.emitters.len()),
        (GLASS, desc.glass.len()),
    ] {
        range.check(length).map_err(invalid)?;
    }
    Ok(())
}

/// An item of the format that is valid or not as a whole (a camera that cannot look at its
/// target, a negative extent): the one test parsing and building both run.
pub trait Checked {
    fn check(&self) -> Result<(), String>;
}

/// An item read from RON and refused, right after it, when it fails its [`Checked::check`].
pub(crate) fn checked<'de, D: Deserializer<'de>, T: Deserialize<'de> + Checked>(
    deserializer: D,
) -> Result<T, D::Error> {
    let item = T::deserialize(deserializer)?;
    item.check().map_err(D::Error::custom)?;
    Ok(item)
}

/// An angle of a lens or projector, in (0, 180) degrees.
pub fn angle(name: &str, degrees: f32) -> Result<(), String> {
    if degrees > 0.0 && degrees < 180.0 {
        Ok(())
    } else {
        Err(format!("{name} must be in (0, 180), got {degrees}"))
    }
}

/// A count read from RON, refused at its position when outside `range`.
pub(crate) fn count<'de, D: Deserializer<'de>>(
    deserializer: D,
    range: &CountRange,
) -> Result<u32, D::Error> {
    let value = u32::deserialize(deserializer)?;
    range.check(value as usize).map_err(D::Error::custom)?;
    Ok(value)
}

/// A list read from RON that stops at the first element past `range` (RON's position is then
/// that element), so a list is never longer than its limit, even in memory; each element is
/// [`Checked`] as it is read.
pub(crate) fn list<'de, D: Deserializer<'de>, T: Deserialize<'de> + Checked>(
    deserializer: D,
    range: &'static CountRange,
) -> Result<Vec<T>, D::Error> {
    struct Bounded<T>(&'static CountRange, PhantomData<T>);
    impl<'de, T: Deserialize<'de> + Checked> Visitor<'de> for Bounded<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "a list of at most {} items", self.0.max)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let mut items = Vec::new();
            while let Some(item) = seq.next_element()? {
                if items.len() == self.0.max as usize {
                    return Err(A::Error::custom(format!(
                        "{} has more than {} items ({})",
                        self.0.field, self.0.max, self.0.why
                    )));
                }
                let item: T = item;
                item.check().map_err(A::Error::custom)?;
                items.push(item);
            }
            Ok(items)
        }
    }
    deserializer.deserialize_seq(Bounded(range, PhantomData))
}

/// `deserialize_with` functions, one per bounded field (serde takes a path, not a value).
macro_rules! bounded {
    ($(count $count:ident = $crange:ident;)* $(list $list:ident: $item:ty = $lrange:ident;)*) => {
        $(pub(crate) fn $count<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
            count(d, &$crange)
        })*
        $(pub(crate) fn $list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<$item>, D::Error> {
            list(d, &$lrange)
        })*
    };
}

bounded! {
    count rooms = ROOMS;
    count procedural_lights = PROCEDURAL_LIGHTS;
    count projector_percent = PROJECTOR_PERCENT;
    count procedural_decals = PROCEDURAL_DECALS;
    count procedural_probes = PROCEDURAL_PROBES;
    count moving_objects = MOVING_OBJECTS;
    count pillars_per_room = PILLARS_PER_ROOM;
    count crates_per_room = CRATES_PER_ROOM;
    count particles = PARTICLES;
    list keyframes: crate::desc::KeyframeDesc = KEYFRAMES;
    list lights: crate::desc::LightDesc = LIGHTS;
    list decals: crate::desc::DecalDesc = DECALS;
    list probes: crate::desc::ProbeDesc = PROBES;
    list emitters: crate::effects::EmitterDesc = EMITTERS;
    list glass: crate::effects::GlassPaneDesc = GLASS;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_name_their_field_and_reason() {
        let error = PROCEDURAL_LIGHTS.check(99_999_999).unwrap_err();
        assert_eq!(
            error,
            "procedural.lights must be in 0..=4096 (the cluster's 12-bit light index), got 99999999"
        );
        assert!(ROOMS.check(0).is_err() && ROOMS.check(1).is_ok() && ROOMS.check(65).is_err());
    }

    /// The ranges hold the packed indices of crate::pack and the level's own arithmetic.
    #[test]
    fn ranges_fit_what_they_are_derived_from() {
        assert_eq!(LIGHTS.max, 1 << 12);
        assert_eq!(PROBES.max, 1 << 8);
        // Boxes of a room: 4 shell, 6 end-wall pieces, 4 corridor, pillars, crates.
        let boxes = ROOMS.max * (4 + 6 + 4 + PILLARS_PER_ROOM.max + CRATES_PER_ROOM.max);
        let mesh_bytes = boxes as usize * 36 * 28;
        assert!(mesh_bytes < 17_000_000, "{mesh_bytes}");
        // Pillars 1.2 m wide, two rows, spaced 30 m / (per_row + 1) along the room.
        let per_row = PILLARS_PER_ROOM.max / 2;
        assert!(30.0 / (per_row + 1) as f32 >= 1.2);
    }
}
