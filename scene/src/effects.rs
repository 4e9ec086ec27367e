//! Effects of the scene that the cluster build does not bin: particle emitters and rough glass
//! panes. Each has a description (the RON format, additive to [`crate::desc::SceneDesc`] with
//! serde defaults, so older scene files parse unchanged) and a checked runtime form.
//!
//! Particles are not simulated on the CPU: a pass derives every particle of an emitter from the
//! emitter, the particle's index and the time (frame index times a fixed step), so any frame can
//! be drawn on its own and a run is the same on every machine.

use glam::{EulerRot, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::desc::SceneError;
use crate::limits::Checked;

/// How an emitter's particles look: lit and alpha-blended, or emissive and additive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EmitterKind {
    /// Grey plumes lit through the particle lighting atlas.
    #[default]
    Smoke,
    /// Small glowing sparks: emission only, added to what is behind them.
    Embers,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterDesc {
    #[serde(default)]
    pub kind: EmitterKind,
    /// Where particles are born (the centre of a horizontal disc).
    #[serde(deserialize_with = "crate::desc::finite3")]
    pub position: [f32; 3],
    /// Radius of the birth disc (metres).
    #[serde(default = "default_spread", deserialize_with = "crate::desc::finite")]
    pub spread: f32,
    /// How far a particle rises over its life (metres).
    #[serde(default = "default_rise", deserialize_with = "crate::desc::finite")]
    pub rise: f32,
    /// Seconds a particle lives.
    #[serde(default = "default_lifetime", deserialize_with = "crate::desc::finite")]
    pub lifetime: f32,
    /// Particles alive at once (at most [`MAX_PARTICLES_PER_EMITTER`]).
    #[serde(
        default = "default_count",
        deserialize_with = "crate::limits::particles"
    )]
    pub count: u32,
    /// Half the width of a particle's billboard (metres).
    #[serde(default = "default_size", deserialize_with = "crate::desc::finite")]
    pub size: f32,
    /// Smoke: albedo; embers: emitted radiance.
    #[serde(default = "default_colour", deserialize_with = "crate::desc::finite3")]
    pub colour: [f32; 3],
}

/// How far a particle sways sideways at the end of its life (metres; shaders/particles.wgsl).
pub const SWAY: f32 = 0.15;

/// The most particles one emitter may have (the particle pass draws `emitter * MAX + i`).
pub const MAX_PARTICLES_PER_EMITTER: u32 = 256;

fn default_spread() -> f32 {
    0.3
}
fn default_rise() -> f32 {
    2.0
}
fn default_lifetime() -> f32 {
    3.0
}
fn default_count() -> u32 {
    48
}
fn default_size() -> f32 {
    0.25
}
fn default_colour() -> [f32; 3] {
    [0.6, 0.6, 0.6]
}

/// A rectangular pane of rough glass, standing on its centre, facing +Z before `yaw_degrees`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlassPaneDesc {
    #[serde(deserialize_with = "crate::desc::finite3")]
    pub center: [f32; 3],
    /// Half width (along the pane's x) and half height (along y), metres.
    #[serde(deserialize_with = "crate::desc::finite2")]
    pub half_size: [f32; 2],
    #[serde(default, deserialize_with = "crate::desc::finite")]
    pub yaw_degrees: f32,
    /// 0: clear glass; 1: as rough as the blur chain goes.
    #[serde(
        default = "default_roughness",
        deserialize_with = "crate::desc::finite"
    )]
    pub roughness: f32,
    /// Transmission colour.
    #[serde(default = "default_tint", deserialize_with = "crate::desc::finite3")]
    pub tint: [f32; 3],
}

fn default_roughness() -> f32 {
    0.5
}
fn default_tint() -> [f32; 3] {
    [0.85, 0.95, 1.0]
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitter {
    pub kind: EmitterKind,
    pub position: Vec3,
    pub spread: f32,
    pub rise: f32,
    pub lifetime: f32,
    pub count: u32,
    pub size: f32,
    pub colour: Vec3,
}

impl Emitter {
    /// A sphere holding every particle the emitter can ever draw: (centre, radius).
    pub fn bounds(&self) -> (Vec3, f32) {
        let centre = self.position + Vec3::Y * (self.rise * 0.5);
        // Particles grow to twice their size as they age and sway up to SWAY sideways (the
        // particle shader's motion, shaders/particles.wgsl).
        let radius = (self.spread * self.spread + self.rise * self.rise * 0.25).sqrt()
            + 2.0 * self.size * std::f32::consts::SQRT_2
            + SWAY;
        (centre, radius)
    }

    /// Particle `particle` of this emitter (scene index `index`) at `seconds`: a pure function,
    /// so every pass that needs a particle (the atlas allocation, the lighting, the billboards)
    /// derives the same one. Staggered births put each particle at its own phase of one cycle;
    /// smoke grows to twice its size ([`Emitter::bounds`] counts on it), embers shrink.
    pub fn particle(&self, index: u32, particle: u32, seconds: f32) -> Particle {
        let phase = seconds / self.lifetime + random(index, particle, 0);
        let age = phase - phase.floor();
        let tau = std::f32::consts::TAU;
        let angle = random(index, particle, 1) * tau;
        let radius = random(index, particle, 2).sqrt() * self.spread;
        let sway = (seconds * 0.9 + random(index, particle, 3) * tau).sin() * SWAY * age;
        let birth =
            self.position + Vec3::new(angle.cos() * radius + sway, 0.0, angle.sin() * radius);
        let smoke = self.kind == EmitterKind::Smoke;
        let (size, strength) = if smoke {
            (
                self.size * (1.0 + age),
                0.55 * (std::f32::consts::PI * age).sin(),
            )
        } else {
            (self.size * (1.0 - 0.5 * age), 1.0 - age)
        };
        Particle {
            centre: birth + Vec3::Y * (self.rise * age),
            size,
            strength,
        }
    }
}

/// One particle of an emitter at one time: where its billboard stands and how strongly it draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// Centre of the camera-facing billboard.
    pub centre: Vec3,
    /// Half the billboard's width (metres).
    pub size: f32,
    /// Opacity of smoke, brightness of embers.
    pub strength: f32,
}

/// The particle shader's hash (PCG-like, u32 wrapping): the same bits on every machine.
fn hash(x: u32) -> u32 {
    let h = x.wrapping_mul(747796405).wrapping_add(2891336453);
    let h = ((h >> ((h >> 28) + 4)) ^ h).wrapping_mul(277803737);
    (h >> 22) ^ h
}

/// A uniform number in [0, 1) of (emitter, particle, salt).
fn random(emitter: u32, particle: u32, salt: u32) -> f32 {
    let x = emitter
        .wrapping_mul(7919)
        .wrapping_add(particle.wrapping_mul(131))
        .wrapping_add(salt);
    (hash(x) & 0xff_ffff) as f32 / 16_777_216.0
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlassPane {
    pub center: Vec3,
    pub half_size: [f32; 2],
    pub rotation: Quat,
    pub roughness: f32,
    pub tint: Vec3,
}

impl GlassPane {
    /// The four corners, counter-clockwise seen from the pane's +Z side.
    pub fn corners(&self) -> [Vec3; 4] {
        let x = self.rotation * Vec3::X * self.half_size[0];
        let y = self.rotation * Vec3::Y * self.half_size[1];
        let c = self.center;
        [c - x - y, c + x - y, c + x + y, c - x + y]
    }

    pub fn normal(&self) -> Vec3 {
        self.rotation * Vec3::Z
    }
}

fn invalid(what: String, message: String) -> SceneError {
    SceneError::Invalid { what, message }
}

impl Checked for EmitterDesc {
    fn check(&self) -> Result<(), String> {
        let check = |name: &str, value: f32, positive: bool| {
            let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
            if ok {
                return Ok(());
            }
            let bound = if positive { "> 0" } else { ">= 0" };
            Err(format!("{name} must be finite and {bound}, got {value}"))
        };
        check("spread", self.spread, false)?;
        check("rise", self.rise, false)?;
        check("lifetime", self.lifetime, true)?;
        check("size", self.size, true)?;
        crate::limits::PARTICLES.check(self.count as usize)?;
        if self
            .position
            .iter()
            .chain(&self.colour)
            .any(|v| !v.is_finite())
        {
            return Err("position and colour must be finite".into());
        }
        Ok(())
    }
}

impl Checked for GlassPaneDesc {
    fn check(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.roughness) {
            return Err(format!(
                "roughness must be in [0, 1], got {}",
                self.roughness
            ));
        }
        if self.half_size.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format!(
                "half_size must be finite and > 0, got {:?}",
                self.half_size
            ));
        }
        let finite = self
            .center
            .iter()
            .chain(&self.tint)
            .chain(std::iter::once(&self.yaw_degrees))
            .all(|v| v.is_finite());
        if !finite {
            return Err("center, tint and yaw_degrees must be finite".into());
        }
        Ok(())
    }
}

pub fn emitter_from_desc(desc: &EmitterDesc, index: usize) -> Result<Emitter, SceneError> {
    desc.check()
        .map_err(|message| invalid(format!("emitters[{index}]"), message))?;
    Ok(Emitter {
        kind: desc.kind,
        position: Vec3::from(desc.position),
        spread: desc.spread,
        rise: desc.rise,
        lifetime: desc.lifetime,
        count: desc.count,
        size: desc.size,
        colour: Vec3::from(desc.colour),
    })
}

pub fn glass_pane_from_desc(desc: &GlassPaneDesc, index: usize) -> Result<GlassPane, SceneError> {
    desc.check()
        .map_err(|message| invalid(format!("glass[{index}]"), message))?;
    Ok(GlassPane {
        center: Vec3::from(desc.center),
        half_size: desc.half_size,
        rotation: Quat::from_euler(EulerRot::YXZ, desc.yaw_degrees.to_radians(), 0.0, 0.0),
        roughness: desc.roughness,
        tint: Vec3::from(desc.tint),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smoke() -> EmitterDesc {
        EmitterDesc {
            kind: EmitterKind::Smoke,
            position: [0.0; 3],
            spread: 0.5,
            rise: 2.0,
            lifetime: 3.0,
            count: 10,
            size: 0.2,
            colour: [0.5; 3],
        }
    }

    #[test]
    fn emitter_bounds_hold_the_birth_disc_and_the_top_of_the_rise() {
        let emitter = emitter_from_desc(&smoke(), 0).unwrap();
        let (centre, radius) = emitter.bounds();
        for p in [Vec3::new(0.5, 0.0, 0.0), Vec3::new(-0.5, 2.0, 0.0)] {
            assert!((p - centre).length() + 0.4 <= radius, "{p} outside");
        }
    }

    #[test]
    fn particles_stay_inside_the_emitter_bounds_and_move_with_time() {
        let emitter = emitter_from_desc(&smoke(), 0).unwrap();
        let (centre, radius) = emitter.bounds();
        for i in 0..emitter.count {
            for seconds in [0.0, 0.7, 2.9, 100.0] {
                let p = emitter.particle(2, i, seconds);
                let corner = p.size * std::f32::consts::SQRT_2;
                assert!(
                    (p.centre - centre).length() + corner <= radius + 1e-4,
                    "{i} {seconds}"
                );
                assert!((0.0..=0.55).contains(&p.strength), "{}", p.strength);
            }
        }
        assert_ne!(emitter.particle(2, 0, 0.0), emitter.particle(2, 0, 0.5));
        assert_ne!(emitter.particle(2, 0, 0.0), emitter.particle(3, 0, 0.0));
        assert_eq!(emitter.particle(2, 5, 1.25), emitter.particle(2, 5, 1.25));
    }

    #[test]
    fn bad_emitters_and_panes_name_the_item() {
        let mut desc = smoke();
        desc.count = MAX_PARTICLES_PER_EMITTER + 1;
        let error = emitter_from_desc(&desc, 3).unwrap_err().to_string();
        assert!(
            error.contains("emitters[3]") && error.contains("count"),
            "{error}"
        );
        let pane = GlassPaneDesc {
            center: [0.0; 3],
            half_size: [1.0, 1.0],
            yaw_degrees: 0.0,
            roughness: 1.5,
            tint: [1.0; 3],
        };
        let error = glass_pane_from_desc(&pane, 1).unwrap_err().to_string();
        assert!(
            error.contains("glass[1]") && error.contains("roughness"),
            "{error}"
        );
    }

    #[test]
    fn pane_corners_span_its_size_around_its_centre() {
        let pane = glass_pane_from_desc(
            &GlassPaneDesc {
                center: [1.0, 2.0, 3.0],
                half_size: [0.5, 0.25],
                yaw_degrees: 90.0,
                roughness: 0.5,
                tint: [1.0; 3],
            },
            0,
        )
        .unwrap();
        let [a, _, c, _] = pane.corners();
        assert!(((a + c) * 0.5).abs_diff_eq(pane.center, 1e-5));
        assert!((a - c).length() - (1.0f32 + 0.25).sqrt() < 1e-5);
        assert!(pane.normal().abs_diff_eq(Vec3::X, 1e-5));
    }
}
