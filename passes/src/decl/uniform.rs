//! A kind's settings uniform: [`settings!`] declares the `#[repr(C)]` struct it uploads, and
//! [`check_layout`] holds it to the WGSL struct of the same name through naga's layouter.

/// The scalar a uniform field is made of, to compare with the WGSL member's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    F32,
    U32,
    I32,
    /// A nested struct: compared by size and offset only.
    Struct,
}

/// A Rust type a [`settings!`] field may have.
pub trait WgslField {
    const SCALAR: Scalar;
}

impl WgslField for f32 {
    const SCALAR: Scalar = Scalar::F32;
}
impl WgslField for u32 {
    const SCALAR: Scalar = Scalar::U32;
}
impl WgslField for i32 {
    const SCALAR: Scalar = Scalar::I32;
}
impl<T: WgslField, const N: usize> WgslField for [T; N] {
    const SCALAR: Scalar = T::SCALAR;
}

/// One field of a settings uniform, as Rust lays it out.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    pub scalar: Scalar,
}

/// A `#[repr(C)]` uniform declared with [`settings!`].
pub trait Uniform: bytemuck::Pod {
    fn fields() -> Vec<Field>;
}

/// Declares a kind's settings uniform: the `#[repr(C)]` Pod struct and its field list, which
/// [`check_layout`] compares with the WGSL struct of the same name. Fields may be `pub` (the
/// structs several kinds share, `clustered/gpu.rs`).
macro_rules! settings {
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $( $(#[doc = $doc:literal])* $fvis:vis $field:ident : $ty:ty ),+ $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
        $vis struct $name {
            $( $(#[doc = $doc])* $fvis $field: $ty, )+
        }

        impl $crate::decl::Uniform for $name {
            fn fields() -> Vec<$crate::decl::Field> {
                vec![$( $crate::decl::Field {
                    name: stringify!($field),
                    offset: std::mem::offset_of!($name, $field),
                    size: std::mem::size_of::<$ty>(),
                    scalar: <$ty as $crate::decl::WgslField>::SCALAR,
                }, )+]
            }
        }
    };
}
pub(crate) use settings;

/// A kind's settings uniform: the WGSL struct it mirrors and its Rust layout.
#[derive(Clone, Copy)]
pub struct SettingsDecl {
    /// The WGSL struct's name.
    pub wgsl: &'static str,
    pub fields: fn() -> Vec<Field>,
    pub size: usize,
}

impl SettingsDecl {
    pub const fn of<S: Uniform>(wgsl: &'static str) -> SettingsDecl {
        SettingsDecl {
            wgsl,
            fields: S::fields,
            size: std::mem::size_of::<S>(),
        }
    }
}

/// `settings`' Rust layout against the WGSL struct `settings.wgsl` of `module`, as naga lays it
/// out for a uniform: the same members by name, offset, size and scalar, and the same size.
pub fn check_layout(module: &naga::Module, settings: &SettingsDecl) -> Result<(), String> {
    let Some((_, ty)) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(settings.wgsl))
    else {
        return Err(format!("the shader has no struct {}", settings.wgsl));
    };
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        return Err(format!("{} is not a struct", settings.wgsl));
    };
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| format!("naga cannot lay out the shader's types: {e}"))?;
    let wgsl: Vec<Field> = members
        .iter()
        .map(|m| Field {
            name: "",
            offset: m.offset as usize,
            size: layouter[m.ty].size as usize,
            scalar: scalar_of(&module.types[m.ty].inner, module).unwrap_or(Scalar::F32),
        })
        .collect();
    let rust = (settings.fields)();
    let name = settings.wgsl;
    for (i, field) in rust.iter().enumerate() {
        let Some(member) = members.get(i) else {
            return Err(format!(
                "{name}: Rust field `{}` (offset {}) has no WGSL member",
                field.name, field.offset
            ));
        };
        let member_name = member.name.as_deref().unwrap_or("?");
        let theirs = &wgsl[i];
        if member_name != field.name
            || theirs.offset != field.offset
            || theirs.size != field.size
            || scalar_of(&module.types[member.ty].inner, module) != Some(field.scalar)
        {
            return Err(format!(
                "{name}: Rust field `{}` ({:?}, {} bytes at offset {}) against WGSL member `{member_name}` ({:?}, {} bytes at offset {})",
                field.name,
                field.scalar,
                field.size,
                field.offset,
                scalar_of(&module.types[member.ty].inner, module),
                theirs.size,
                theirs.offset
            ));
        }
    }
    if let Some(extra) = members.get(rust.len()) {
        return Err(format!(
            "{name}: WGSL member `{}` (offset {}) has no Rust field",
            extra.name.as_deref().unwrap_or("?"),
            extra.offset
        ));
    }
    if *span as usize != settings.size {
        return Err(format!(
            "{name}: {span} bytes in WGSL, {} in Rust",
            settings.size
        ));
    }
    Ok(())
}

/// The scalar a WGSL type is made of (vectors, matrices and arrays of it).
fn scalar_of(inner: &naga::TypeInner, module: &naga::Module) -> Option<Scalar> {
    let scalar = match inner {
        naga::TypeInner::Scalar(s)
        | naga::TypeInner::Vector { scalar: s, .. }
        | naga::TypeInner::Matrix { scalar: s, .. }
        | naga::TypeInner::Atomic(s) => *s,
        naga::TypeInner::Array { base, .. } => {
            return scalar_of(&module.types[*base].inner, module);
        }
        naga::TypeInner::Struct { .. } => return Some(Scalar::Struct),
        _ => return None,
    };
    match (scalar.kind, scalar.width) {
        (naga::ScalarKind::Float, 4) => Some(Scalar::F32),
        (naga::ScalarKind::Uint, 4) => Some(Scalar::U32),
        (naga::ScalarKind::Sint, 4) => Some(Scalar::I32),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    settings! {
        struct Three {
            radius: f32,
            samples: u32,
            pad: [u32; 2],
        }
    }

    fn module(wgsl: &str) -> naga::Module {
        naga::front::wgsl::parse_str(wgsl).unwrap()
    }

    const DECL: SettingsDecl = SettingsDecl::of::<Three>("Three");

    #[test]
    fn a_matching_struct_passes() {
        let m = module("struct Three { radius: f32, samples: u32, pad: vec2<u32> };");
        assert_eq!(check_layout(&m, &DECL), Ok(()));
    }

    #[test]
    fn a_field_on_one_side_only_fails() {
        let extra_wgsl =
            module("struct Three { radius: f32, samples: u32, pad: vec2<u32>, more: f32 };");
        let error = check_layout(&extra_wgsl, &DECL).unwrap_err();
        assert!(
            error.contains("`more` (offset 16) has no Rust field"),
            "{error}"
        );
        let missing_wgsl = module("struct Three { radius: f32, samples: u32 };");
        let error = check_layout(&missing_wgsl, &DECL).unwrap_err();
        assert!(
            error.contains("Rust field `pad` (offset 8) has no WGSL member"),
            "{error}"
        );
        // A field added in the middle on the WGSL side shifts the next member.
        let shifted =
            module("struct Three { radius: f32, extra: f32, samples: u32, pad: vec2<u32> };");
        let error = check_layout(&shifted, &DECL).unwrap_err();
        assert!(error.contains("WGSL member `extra`"), "{error}");
    }

    #[test]
    fn alignment_types_and_size_are_compared() {
        // vec2 aligns to 8: after one f32 it starts at 8, where Rust's [u32; 2] follows at 4.
        settings! {
            struct Packed { a: f32, b: [u32; 2], c: f32 }
        }
        let m = module("struct Packed { a: f32, b: vec2<u32>, c: f32 };");
        let error = check_layout(&m, &SettingsDecl::of::<Packed>("Packed")).unwrap_err();
        assert!(
            error.contains("offset 4") && error.contains("offset 8"),
            "{error}"
        );
        let float = module("struct Three { radius: f32, samples: f32, pad: vec2<u32> };");
        let error = check_layout(&float, &DECL).unwrap_err();
        assert!(error.contains("U32") && error.contains("F32"), "{error}");
        assert!(check_layout(&float, &SettingsDecl::of::<Three>("Four")).is_err());
    }
}
